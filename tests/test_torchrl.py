"""The env under TorchRL's own PettingZoo client, unmodified: specs inferred from it check out, state included."""

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("torchrl")

from torchrl.envs.libs.pettingzoo import PettingZooWrapper  # noqa: E402
from torchrl.envs.utils import check_env_specs  # noqa: E402

import chainenv  # noqa: E402


@pytest.mark.parametrize("fields", [dict(n_robots=3, prey_distance=0.6), dict(n_robots=2, prey_distance=None)])
def test_pettingzoo_wrapper_specs_check_out_with_state(fields):
    env = PettingZooWrapper(chainenv.parallel_env(**fields), return_state=True, seed=0)
    assert env.parallel  # the wrapper saw a ParallelEnv
    check_env_specs(env, seed=0)
    n = fields["n_robots"]
    rollout = env.rollout(20)
    state = chainenv.parallel_env(**fields).state_layout
    assert rollout["next", "state"].shape == (20, state.size)
    group = next(iter(env.group_map))
    assert rollout[group, "observation"].shape[:2] == (20, n)
    assert rollout["next", group, "info", "path_robots"].shape == (20, n, n)
    assert (rollout["next", group, "info", "first_path_time"] == chainenv.NOT_YET).all()  # no path in 2.4 s
    times = rollout["next", group, "info", "time"][:, 0].numpy()
    assert np.allclose(times, 0.12 * np.arange(1, 21), atol=1e-5)
