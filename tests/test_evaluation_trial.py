"""run_trial: reproducible from its seeds, samples at the requested instants, reports policy behaviours as such."""

import dataclasses

import numpy as np
import pytest

from chainenv import Led, make_action
from evaluation import ArrayPolicy, PolicySpec, PolicyUnavailable, Setup, make_policy, run_trial
from evaluation.policies import resolve_spec
from evaluation.trial import default_policy_seed


class StillGreen:
    """Stands still showing green; reports every robot as a chain member."""

    def reset(self, agents, seed):
        self.agents = agents

    def act(self, observations):
        return {a: make_action(0.0, 0.0, Led.GREEN) for a in self.agents}

    @property
    def behaviours(self):
        return np.full(len(self.agents), 2)


class DictOnly:
    """A policy's dict API alone (no `act_array`), so that `run_trial` drives it through the env's dict API."""

    def __init__(self, policy):
        self.policy = policy

    def reset(self, agents, seed):
        self.policy.reset(agents, seed)

    def act(self, observations):
        return self.policy.act(observations)

    @property
    def behaviours(self):
        return self.policy.behaviours


def without_wall_time(result):
    return dataclasses.replace(result, wall_time=0.0)


def test_random_policy_trial_is_reproducible():
    runs = [run_trial(PolicySpec("random"), Setup(3, 0.6), seed=4, time_limit=20, sample_times=(0, 10, 20))
            for _ in range(2)]
    assert without_wall_time(runs[0]) == without_wall_time(runs[1])
    other = run_trial(PolicySpec("random"), Setup(3, 0.6), seed=5, time_limit=20, sample_times=(0, 10, 20))
    assert without_wall_time(other) != without_wall_time(runs[0])


def test_trial_runs_to_the_time_limit_and_samples_each_instant():
    result = run_trial(PolicySpec("random"), Setup(3, None), seed=0, time_limit=12, sample_times=(12, 0, 6))
    assert not result.success and result.completion_time is None and result.path_robots is None
    assert result.steps == 100 and result.sim_time == pytest.approx(12.0)
    assert [s.time for s in result.samples] == [0.0, 6.0, 12.0]
    rates = [s.exploration for s in result.samples]
    assert rates == sorted(rates) and rates[0] == 0.0
    assert all(s.behaviours is None for s in result.samples)
    assert result.policy_seed == default_policy_seed(0) != 0


def test_policy_reported_behaviours_and_lit_robots_explore():
    result = run_trial(StillGreen(), Setup(4, None), seed=1, time_limit=2.4, sample_times=(0, 2.4))
    assert result.samples[0].behaviours == (0, 0, 4, 0)
    assert result.samples[0].exploration == 0.0  # LEDs are off until the first action
    assert result.samples[1].exploration > 0.2


def test_sample_time_outside_the_trial_is_refused():
    with pytest.raises(ValueError, match="outside the trial"):
        run_trial(PolicySpec("random"), Setup(3, None), seed=0, time_limit=5, sample_times=(6,))


def test_normalised_completion_time():
    result = dataclasses.replace(run_trial(PolicySpec("random"), Setup(3, 0.6), seed=0, time_limit=1),
                                 completion_time=100.0)
    assert result.normalised_completion_time == 300.0


def test_registry_errors_are_clear_and_defaults_join_the_key():
    with pytest.raises(PolicyUnavailable, match="unknown policy 'nope'"):
        make_policy(PolicySpec("nope"), seed=0)
    with pytest.raises(PolicyUnavailable, match="cannot import"):
        make_policy(PolicySpec("no_such_module.Policy"), seed=0)
    spec = resolve_spec(PolicySpec("reference", {"p_explore_to_chain": 1}))
    assert spec.params == {"p_explore_to_chain": 1.0, "p_chain_to_explore": 2.0**-8}
    assert isinstance(spec.params["p_explore_to_chain"], float)


def test_the_code_version_follows_the_sources_that_make_a_trial(tmp_path):
    import shutil
    from pathlib import Path

    from evaluation.trial import TRIAL_CODE, code_version, source_digest

    root = Path(__file__).resolve().parent.parent
    for entry in TRIAL_CODE:
        source, copy = root / entry, tmp_path / entry
        if source.is_dir():
            shutil.copytree(source, copy, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            copy.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy(source, copy)
    assert code_version().endswith(f"/code-{source_digest(tmp_path)}"), "the copy is the code this process runs"
    before = source_digest(tmp_path)
    controller = tmp_path / "policies" / "controller.py"
    controller.write_text(controller.read_text().replace("REACHED = 0.35", "REACHED = 0.36"))
    changed = source_digest(tmp_path)
    assert changed != before, "a controller change must change every trial's key"
    (tmp_path / "evaluation" / "measures.py").write_text("# another measure\n")
    assert source_digest(tmp_path) not in (before, changed)


@pytest.mark.parametrize("setup, seed, time_limit", [(Setup(5, 0.6), 0, 600), (Setup(10, 1.2), 2, 120)])
def test_reference_trial_through_the_array_path_equals_the_dict_path(setup, seed, time_limit):
    """The reference controller has `act_array`, so `run_trial` drives it through `ChainEnv.step_array`; the
    same controller behind the dict API alone gives the same trial (outcome, times, path, samples)."""
    spec = PolicySpec("reference")
    reference = make_policy(spec, seed=0)
    assert isinstance(reference, ArrayPolicy) and not isinstance(DictOnly(reference), ArrayPolicy)
    samples = (0, 60, time_limit)
    by_array = run_trial(spec, setup, seed, time_limit=time_limit, sample_times=samples)
    by_dict = run_trial(DictOnly(make_policy(spec, seed=0)), setup, seed, time_limit=time_limit,
                        sample_times=samples)
    assert without_wall_time(by_array) == without_wall_time(by_dict)
    assert by_array.success == (setup.prey_distance == 0.6)  # (5, 0.6) seed 0 succeeds within 600 s
