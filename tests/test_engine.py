"""The compiled trial engine (`evaluation.engine`): its controller step is `ChainController`'s, a trial's result
depends on nothing but the trial, and bad input is refused by name."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import chainenv
from chainenv import batch_kernels as bk
from chainenv import kernels
from evaluation import engine_kernels as ek
from evaluation.engine import EngineTrial, _BatchRunner, run_compiled
from evaluation.measures import TolerantHold
from evaluation.setups import Setup
from policies import ChainController, schemas

MEMORY = {"behaviour": 0, "follow": 1, "homeward": 2, "circle_sign": 3, "turn_steps": 4, "turn_sign": 5, "look": 10}
"""The controller's memory arrays and their places in the engine's `ctrl` tuple."""


def comparable(result):
    """A TrialResult without its wall time (the one field that differs between reruns)."""
    return dataclasses.replace(result, wall_time=0.0)


@pytest.mark.parametrize("fields, seed, p, params", [
    (dict(n_robots=10, prey_distance=0.6), 0, (0.5, 0.01), ()),
    (dict(n_robots=20, prey_distance=1.2), 1, (0.125, 0.004), ()),
    (dict(n_robots=10, prey_distance=1.2), 3, (0.5, 0.01), (("nest_look_steps", 40.0),)),
    (dict(n_robots=8, prey_distance=None, ir_count=8, blobs_per_colour=2), 2, (1.0, 0.5), ())])
def test_the_engines_controller_step_is_chaincontrollers(fields, seed, p, params):
    """Given the same observations and draws, the engine's controller step (its constants, memory layout, kernel
    calls and action split) gives ChainController's actions, memory, wheels and LEDs at every step of an episode."""
    env = chainenv.parallel_env(**fields)
    observations, _ = env.reset(seed=seed)
    n = env.config.n_robots
    reference = ChainController(*p, layout=env.layout, **dict(params))
    reference.reset(env.possible_agents, seed)
    draws = np.random.default_rng(seed)  # the reference's stream, replayed
    runner = _BatchRunner(env.config.replace(prey_distance=None), 2, 1)
    ctrl = runner.ctrl
    b = 1
    ctrl[6][b] = runner._constants(*p, params)
    ctrl[3][b] = draws.choice([-1.0, 1.0], size=n)  # ChainController.reset's circle signs
    ctrl[5][b] = 1.0
    actions = np.zeros((n, 6), dtype=np.float32)
    wheels, leds = np.zeros((n, 2)), np.zeros(n, dtype=np.int64)
    behaviours = set()
    for _ in range(800):
        obs = np.stack([observations[a] for a in env.possible_agents])
        expected = reference.act(observations)
        join, leave = draws.random(n), draws.random(n)
        starts, signs = np.zeros(n, dtype=np.int64), np.zeros(n)
        if ek.controller_transition(obs, b, ctrl, join, leave):
            starts, signs = schemas.search_turn_draws(draws, n)
        ek.controller_act(obs, b, ctrl, starts, signs, actions, wheels, leds)
        np.testing.assert_array_equal(actions, np.stack([expected[a] for a in env.possible_agents]))
        for name, index in MEMORY.items():
            np.testing.assert_array_equal(ctrl[index][b], getattr(reference, name), err_msg=name)
        env_wheels, env_leds = np.zeros((n, 2)), np.zeros(n, dtype=np.int64)
        kernels.split_actions(actions.astype(np.float64), env_wheels, env_leds)
        np.testing.assert_array_equal(wheels, env_wheels)
        np.testing.assert_array_equal(leds, env_leds)
        behaviours.update(reference.behaviour.tolist())
        observations, *_ = env.step(expected)
        if not env.agents:
            break
    assert behaviours >= {0, 1, 2}


def test_the_controllers_observation_differs_from_the_full_one_only_where_the_controller_does_not_read():
    """The engine observes with bearings only for each colour's nearest blob (`CONTROLLER_BEARINGS`): the same
    noise drawn, every other element the same bits, and the controller's actions and memory the same from both."""
    config = chainenv.make_config(n_robots=20, prey_distance=None)
    runner = _BatchRunner(config, 3, 1)
    trials = [EngineTrial(Setup(20, 1.2), seed, 0.5, 2.0**-6) for seed in range(3)]
    runner.run([(0, dataclasses.replace(trials[0], time_limit=0.12))])  # sizes the measures' arrays
    for b, trial in enumerate(trials):
        runner._start(b, trial)
    w = runner.world
    k, n_ir = config.blobs_per_colour, config.ir_count
    records = w.obs.shape[2] - n_ir - kernels.N_LEDS
    bearing = np.zeros(w.obs.shape[2], dtype=bool)  # the cos and sin elements of records beyond the first
    for colour in range(kernels.N_COLOURS):
        for q in range(ek.CONTROLLER_BEARINGS, k):
            at = n_ir + (colour * k + q) * kernels.BLOB_FIELDS
            bearing[at:at + 2] = True
    assert records == kernels.N_COLOURS * k * kernels.BLOB_FIELDS and bearing.sum() == 2 * 4 * (k - 1)
    rng = w.field("rng")
    further = 0
    for _ in range(12):
        ek.run(w.arrays, w.params, w.ir_offsets, w.high, w.obs, w.sense, w.physics, runner.ctrl, runner.meas,
               runner.work, runner.status, runner.max_steps, 50)
        for b in range(3):
            start = rng[b].copy()
            full = np.zeros_like(w.obs[b])
            bk.observe(w.arrays, b, w.params, w.ir_offsets, w.high, full, w.sense)
            after_full = rng[b].copy()
            rng[b] = start
            reduced = np.zeros_like(w.obs[b])
            bk.observe(w.arrays, b, w.params, w.ir_offsets, w.high, reduced, w.sense, ek.CONTROLLER_BEARINGS)
            np.testing.assert_array_equal(rng[b], after_full)
            np.testing.assert_array_equal(reduced[:, ~bearing].view(np.uint32), full[:, ~bearing].view(np.uint32))
            further += int(np.count_nonzero(full[:, bearing]))
            actions = []
            for o in (full, reduced):
                ctrl = tuple(a.copy() for a in runner.ctrl)
                draws = np.random.default_rng(b)
                n = o.shape[0]
                starts, signs = draws.integers(3, 15, n), draws.choice([-1.0, 1.0], n)
                ek.controller_transition(o, b, ctrl, draws.random(n), draws.random(n))
                out = np.zeros((n, 6), dtype=np.float32)
                ek.controller_act(o, b, ctrl, starts, signs, out, np.zeros((n, 2)), np.zeros(n, dtype=np.int64))
                actions.append((out, [c[b] for c in ctrl[:6]]))
            np.testing.assert_array_equal(actions[0][0], actions[1][0])
            for got, expected in zip(actions[1][1], actions[0][1]):
                np.testing.assert_array_equal(got, expected)
    assert further > 100  # the full observation had bearings there: the states are crowded enough to test it


TRIALS = [EngineTrial(Setup(5, 0.6), 3, 1.0, 0.5, time_limit=90.0, sample_times=(0.0, 30.0, 90.0)),
          EngineTrial(Setup(5, None), 4, 0.25, 2.0**-6, time_limit=60.0, sample_times=(0.0, 60.0)),
          EngineTrial(Setup(10, 1.8), 5, time_limit=60.0)]


def test_a_trials_result_does_not_depend_on_its_batch():
    """Alone, in a batch of 64 among other trials, in any order, with refills: the same result."""
    alone = [comparable(run_compiled([t])[0]) for t in TRIALS]
    fillers = [EngineTrial(Setup(n, d), seed, time_limit=60.0) for n, d in ((5, 0.6), (10, 1.2), (10, None))
               for seed in range(20)]
    batch = TRIALS + fillers + [TRIALS[0]]
    in_batch = [comparable(r) for r in run_compiled(batch, batch_size=64)]
    assert in_batch[:3] == alone and in_batch[-1] == alone[0]
    order = np.random.default_rng(0).permutation(len(batch))
    shuffled = run_compiled([batch[i] for i in order], batch_size=7)
    assert [comparable(r) for r in shuffled] == [in_batch[i] for i in order]


def test_same_seeds_same_results():
    assert [comparable(r) for r in run_compiled(TRIALS)] == [comparable(r) for r in run_compiled(TRIALS)]


def test_results_are_recorded_as_run_trial_records_them():
    first, no_prey, limit = run_compiled(TRIALS)
    assert [s.time for s in first.samples] == [0.0, 30.0, 90.0][:len(first.samples)]
    assert first.samples[0].exploration == 0.0 and first.samples[0].behaviours == (5, 0, 0, 0)
    for result in (first, no_prey):
        assert all(sum(s.behaviours) == result.setup.n_robots for s in result.samples)
        assert [s.exploration for s in result.samples] == sorted(s.exploration for s in result.samples)
    assert no_prey.success is False and no_prey.steps == 500 and no_prey.sim_time == 60.0
    assert len(no_prey.samples) == 2 and no_prey.samples[1].exploration > 0
    assert limit.samples == () and limit.policy_seed == TRIALS[2].resolved_policy_seed
    if first.success:
        assert first.completion_time is not None and first.path_robots
        assert first.first_path_time <= first.completion_time
        assert abs(first.sim_time - first.completion_time - 100.0) < 0.13


def test_the_reference_controller_finds_short_paths():
    results = run_compiled([EngineTrial(Setup(10, 0.6), seed, 1.0, 0.5, time_limit=600.0) for seed in range(6)])
    assert sum(r.success for r in results) >= 4


@pytest.mark.parametrize("trial, match", [
    (EngineTrial(Setup(10_000, 1.8), 0), "setup 10000x1.8"),
    (EngineTrial(Setup(10, 9.0), 0), "prey_distance"),
    (EngineTrial(Setup(10, 1.8), -1), "seed"),
    (EngineTrial(Setup(10, 1.8), 0, 1.5), "p_explore_to_chain"),
    (EngineTrial(Setup(10, 1.8), 0, time_limit=float("nan")), "time_limit"),
    (EngineTrial(Setup(10, 1.8), 0, time_limit=10.0, sample_times=(20.0,)), "sample time"),
    (EngineTrial(Setup(10, 1.8), 0, config_overrides={"n_robot": 3}), "n_robot"),
])
def test_bad_trials_are_refused_by_name_before_any_runs(trial, match):
    with pytest.raises(ValueError, match=match):
        run_compiled([TRIALS[2], trial])


def test_bad_batch_arguments_are_refused_by_name():
    with pytest.raises(ValueError, match="batch_size"):
        run_compiled(TRIALS, batch_size=0)
    with pytest.raises(ValueError, match="steps_per_call"):
        run_compiled(TRIALS, steps_per_call=1.5)


def test_a_cells_controller_parameters_reach_the_compiled_controller():
    from evaluation import PolicySpec
    from evaluation.engine import trial_of
    from evaluation.sweep import make_cells

    (cell,) = make_cells([PolicySpec("reference", {"orbit_radius": 0.22, "prey_join_distance": 0.375})],
                         [Setup(10, 1.8)], [0], 100.0)
    trial = trial_of(cell)
    assert trial.model_params == (("orbit_radius", 0.22), ("prey_join_distance", 0.375))
    runner = _BatchRunner(chainenv.make_config(n_robots=10, prey_distance=1.8), 1, 1)
    constants = runner._constants(trial.p_explore_to_chain, trial.p_chain_to_explore, trial.model_params)
    expected = ChainController(trial.p_explore_to_chain, trial.p_chain_to_explore, orbit_radius=0.22,
                               prey_join_distance=0.375)._kernel_constants
    np.testing.assert_array_equal(constants, expected)
    assert not np.array_equal(constants, runner._constants(trial.p_explore_to_chain, trial.p_chain_to_explore))


def test_the_engines_tolerant_test_is_tolerant_holds():
    """`engine_kernels.tolerant_update` against `measures.TolerantHold` on random path records with short and long
    breaks: the same completion time, to the bit."""
    config = chainenv.make_config(success_hold_time=3.0)
    rng = np.random.default_rng(0)
    for _ in range(200):
        reference = TolerantHold(config)
        state = np.array([np.nan, -np.inf, np.nan])
        limits = np.array([reference.required, reference.longest_step])
        runs = rng.integers(1, 30, size=12)  # alternating stretches with and without a path, in control steps
        step = 0
        for k, length in enumerate(runs):
            for _ in range(length):
                now = round(step * config.control_dt, 9)
                reference.update(now, k % 2 == 1)
                ek.tolerant_update(state, now, k % 2 == 1, limits)
                step += 1
        assert (reference.completion_time is None) == np.isnan(state[2])
        assert reference.completion_time is None or reference.completion_time == state[2]


def test_engine_trials_record_the_tolerant_test_beside_the_strict_one():
    results = run_compiled([EngineTrial(Setup(10, 1.8), seed, time_limit=1500.0) for seed in range(6)])
    assert any(r.success for r in results)
    for r in results:
        if r.success:
            assert r.tolerant_success and r.tolerant_completion_time <= r.completion_time
        if r.tolerant_success:
            assert r.first_path_time is not None and r.first_path_time <= r.tolerant_completion_time
