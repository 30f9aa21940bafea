"""The optimised env reproduces trajectories recorded from the original code, bit for bit.

`tests/data/speed_equivalence.npz` was recorded from the code as it stood before the speed work (issue 7), by
`python tests/test_speed_equivalence.py --record`. Each scenario stores, per step: a SHA-256 digest of the stacked
float32 observations, the rewards, the true positions, headings and LEDs, the chain depths and whether a path
exists; and the full observations every `FULL_EVERY` steps (so that a mismatch can be located, not just detected).
"random" scenarios draw their actions from a fixed generator; "replay" scenarios replay actions stored in the
fixture, which `policies.ChainController` produced at recording time (so chains and paths form), so that the test
does not depend on the controller, which may change. Do not re-record unless the model itself is meant to change.
"""

from __future__ import annotations

import hashlib
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

import chainenv

FIXTURE = Path(__file__).parent / "data" / "speed_equivalence.npz"
FULL_EVERY = 25


@dataclass(frozen=True)
class Scenario:
    name: str
    fields: dict
    seed: int
    steps: int
    driver: str  # "random" / "random64": uniform actions from a fixed generator; "replay": stored controller actions


SCENARIOS = (
    Scenario("random_n10_d18", dict(n_robots=10, prey_distance=1.8), seed=7, steps=300, driver="random"),
    Scenario("controller_n10_d06", dict(n_robots=10, prey_distance=0.6), seed=3, steps=600, driver="replay"),
    Scenario("controller_n20_noprey_shaped", dict(n_robots=20, prey_distance=None, reward="shaped"), seed=11,
             steps=200, driver="replay"),
    Scenario("random_n20_d12_float64", dict(n_robots=20, prey_distance=1.2), seed=5, steps=150, driver="random64"),
)


def digest(a: np.ndarray) -> bytes:
    return hashlib.sha256(np.ascontiguousarray(a).tobytes()).digest()


def run(scenario: Scenario, replay: np.ndarray | None = None, package=chainenv) -> dict[str, np.ndarray]:
    """One scenario's trajectory, as the arrays the fixture stores. A "replay" scenario replays `replay`
    (steps, n, 6), or records the actions of a fresh `ChainController` when `replay` is None."""
    env = package.parallel_env(**scenario.fields)
    obs, _ = env.reset(seed=scenario.seed)
    agents = list(env.possible_agents)
    action_rng = np.random.default_rng(1000 + scenario.seed)
    controller = None
    if scenario.driver == "replay" and replay is None:
        from policies import ChainController

        controller = ChainController(0.125, 0.004, layout=env.layout)
        controller.reset(agents, scenario.seed)
    trace: dict[str, list] = {k: [] for k in ("digest", "reward", "positions", "headings", "leds", "depths",
                                              "has_path", "full_obs", "actions")}

    def record(obs: dict, reward: float) -> None:
        stack = np.stack([obs[a] for a in agents])
        state = env.world_state
        trace["digest"].append(np.frombuffer(digest(stack), dtype=np.uint8))
        trace["reward"].append(reward)
        trace["positions"].append(state.positions)
        trace["headings"].append(state.headings)
        trace["leds"].append(state.leds)
        trace["depths"].append(env.chain_analysis.depths)
        trace["has_path"].append(env.chain_analysis.has_path)
        if len(trace["digest"]) % FULL_EVERY == 1:
            trace["full_obs"].append(stack)

    record(obs, 0.0)
    for step in range(scenario.steps):
        if controller is not None:
            actions = controller.act(obs)
            trace["actions"].append(np.stack([actions[a] for a in agents]))
        elif replay is not None:
            actions = {a: replay[step, i] for i, a in enumerate(agents)}
        else:
            dtype = np.float64 if scenario.driver == "random64" else np.float32
            matrix = action_rng.uniform(-1.2, 1.2, (len(agents), 6)).astype(dtype)
            actions = {a: matrix[i] for i, a in enumerate(agents)}
        obs, rewards, terminations, truncations, _ = env.step(actions)
        record(obs, rewards[agents[0]])
        if not env.agents:
            break
    return {f"{scenario.name}/{k}": np.asarray(v) for k, v in trace.items() if len(v)}


def platform_probe() -> dict[str, np.ndarray]:
    """numpy's cos, sin, hypot and arctan2 on fixed arguments: which bits this machine's numpy gives (arctan2 is SVML
    on AVX-512 machines, libm elsewhere)."""
    x, y = np.random.default_rng(2026).uniform(-3.0, 3.0, (2, 512))
    return {"probe/cos": np.cos(x), "probe/sin": np.sin(x), "probe/hypot": np.hypot(x, y),
            "probe/arctan2": np.arctan2(y, x)}


def load_fixture() -> dict[str, np.ndarray]:
    with np.load(FIXTURE) as data:
        return {k: data[k] for k in data.files}


@pytest.fixture(scope="module")
def expected() -> dict[str, np.ndarray]:
    """The recorded trajectories; skipped where numpy's elementary functions give other bits than on the recording
    machine (the original code would not reproduce them there either)."""
    data = load_fixture()
    for key, value in platform_probe().items():
        if not np.array_equal(data[key], value):
            pytest.skip(f"numpy's {key.split('/')[1]} differs from the recording machine's: the fixture is specific "
                        "to that platform (tests/test_kernels.py still checks kernels == references here)")
    return data


@pytest.mark.parametrize("scenario", SCENARIOS, ids=lambda s: s.name)
def test_trajectory_is_bit_identical_to_the_recorded_one(scenario, expected):
    got = run(scenario, replay=expected.get(f"{scenario.name}/actions"))
    prefix = f"{scenario.name}/"
    for key in ("positions", "headings"):
        a, b = expected[prefix + key], got[prefix + key]
        assert a.shape == b.shape and a.dtype == b.dtype, key
        if not np.array_equal(a, b):
            step = int(np.flatnonzero((a != b).reshape(len(a), -1).any(axis=1))[0])
            pytest.fail(f"{key} differ first at step {step}: max |diff| {np.max(np.abs(a - b)):.3g}")
    for key in ("full_obs", "digest", "reward", "leds", "depths", "has_path"):
        a, b = expected[prefix + key], got[prefix + key]
        assert a.shape == b.shape and a.dtype == b.dtype, key
        if not np.array_equal(a, b):
            step = int(np.flatnonzero((a != b).reshape(len(a), -1).any(axis=1))[0])
            pytest.fail(f"{key} differ first at record {step}")


def test_fixture_exercises_chains_and_paths():
    """The recorded scenarios cover lit robots of every colour, nest-rooted chains and at least one path."""
    data = load_fixture()
    leds = np.concatenate([data[f"{s.name}/leds"].ravel() for s in SCENARIOS])
    assert set(np.unique(leds)) == {0, 1, 2, 3}
    assert max(data[f"{s.name}/depths"].max() for s in SCENARIOS) >= 2
    assert any(data[f"{s.name}/has_path"].any() for s in SCENARIOS)


if __name__ == "__main__":
    if "--record" not in sys.argv:
        sys.exit("usage: python tests/test_speed_equivalence.py --record   (only when the model is meant to change)")
    arrays: dict[str, np.ndarray] = {}
    for s in SCENARIOS:
        arrays.update(run(s))
    arrays.update(platform_probe())
    FIXTURE.parent.mkdir(exist_ok=True)
    np.savez_compressed(FIXTURE, **arrays)
    print(f"wrote {FIXTURE} ({FIXTURE.stat().st_size / 1024:.0f} KiB)")


def _mixed_actions(agents: list[str], rng: np.random.Generator) -> list[dict]:
    """Valid action dicts of many kinds: arrays of several dtypes, lists, reordered keys, values beyond [-1, 1]."""
    matrix = rng.uniform(-1.5, 1.5, (len(agents), 6))
    kinds = [
        {a: matrix[i].astype(np.float32) for i, a in enumerate(agents)},
        {a: matrix[i] for i, a in enumerate(agents)},
        {a: matrix[i].astype(np.float16) for i, a in enumerate(agents)},
        {a: (matrix[i] > 0).astype(bool) for i, a in enumerate(agents)},
        {a: np.round(matrix[i]).astype(np.int64) for i, a in enumerate(agents)},
        {a: matrix[i].tolist() for i, a in enumerate(agents)},
        {a: matrix[i] if i % 2 else matrix[i].astype(np.float32) for i, a in enumerate(agents)},
        {a: matrix[i] for i, a in reversed(list(enumerate(agents)))},
    ]
    return kinds


def test_action_dict_gives_each_agents_action_as_float64():
    """The dict layer's one `np.array` over the values gives, bit for bit, each agent's action converted alone."""
    env = chainenv.parallel_env(n_robots=5)
    env.reset(seed=0)
    for actions in _mixed_actions(env.agents, np.random.default_rng(0)):
        matrix = env._action_matrix(actions)
        alone = np.stack([np.asarray(actions[a]).astype(np.float64) for a in env.agents])
        assert matrix.dtype == np.float64
        assert np.array_equal(matrix.view(np.uint64), alone.view(np.uint64))


@pytest.mark.parametrize("bad, message", [
    ("nan", "action of robot_1 is not finite: [nan, nan, nan, nan, nan, nan]"),
    ("shape", "action of robot_0 has shape (1, 6), expected (6,)"),
    ("text", "action of robot_2 is not numeric: 'forward'"),
    ("missing", "no action for agent(s) ['robot_0']; every robot acts every step"),
    ("unknown", "actions for unknown agent(s) ['robot_9']"),
    ("ragged", "action of robot_1 has shape (5,), expected (6,)"),
    ("first", "action of robot_0 is not finite: [0.0, 0.0, inf, 0.0, 0.0, 0.0]"),
])
def test_bad_action_dict_gets_the_per_agent_message(bad, message):
    """The messages of the per-agent checks the dict API has always given; the first culprit in agent order."""
    env = chainenv.parallel_env(n_robots=3)
    env.reset(seed=0)
    actions = {a: np.zeros(6, dtype=np.float32) for a in env.agents}
    if bad == "nan":
        actions["robot_1"] = np.full(6, np.nan)
    elif bad == "shape":
        actions = {a: np.zeros((1, 6)) for a in env.agents}
    elif bad == "text":
        actions["robot_2"] = "forward"
    elif bad == "missing":
        del actions["robot_0"]
    elif bad == "unknown":
        actions["robot_9"] = np.zeros(6)
    elif bad == "ragged":
        actions["robot_1"] = np.zeros(5)
    elif bad == "first":  # a non-finite action before a non-numeric one
        actions["robot_0"] = np.array([0, 0, np.inf, 0, 0, 0])
        actions["robot_1"] = "forward"
    with pytest.raises(ValueError) as error:
        env.step(actions)
    assert str(error.value) == message
