"""The compiled, batched trial engine: many trials of the reference controller at once, each a `TrialResult`.

    results = run_compiled([EngineTrial(Setup(10, 1.8), seed) for seed in range(100)])

(Learned models run on it too, `EngineTrial(..., learned=spec)`: `evaluation.learned_engine`.) Trials are grouped
by N (and config overrides, and model); each group runs in a `chainenv.batch.BatchWorld` of up to
`batch_size` slots, refilled from the group's queue as trials end, and the loop (`evaluation.engine_kernels`) runs
the physics, sensing, path test, measures and the controller's own kernels for many control steps per call. A
trial's result depends only on its setup, seeds, parameters and time limit, never on its batch: a slot is laid out
from the trial's seed exactly as `ChainEnv.reset` lays it out, and draws its noise and the controller's numbers from
its own streams. The physics is the engine's own contact model, not pymunk (docs/engine-validation.md), so results
differ from the env engine's trial by trial and agree in distribution; they are stored under their own code version.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any
from collections.abc import Sequence

import numpy as np

import chainenv
from chainenv.batch import BatchWorld, check_seed, stream_state
from evaluation import engine_kernels as ek
from evaluation.measures import ExplorationGrid, TolerantHold
from evaluation.policies import REFERENCE_DEFAULTS, PolicySpec
from evaluation.setups import TIME_LIMIT, Setup
from evaluation.trial import Sample, TrialResult, _sample_steps, code_version, default_policy_seed
from policies import ChainController, ControllerParams, schemas
from policies.controller_kernels import CONSTANT_NAMES

if TYPE_CHECKING:
    from evaluation.sweep import Cell

ENGINE_VERSION = 1
"""Bumped whenever a change to the compiled engine changes what a trial gives (part of every stored key)."""
ENGINES = ("env", "compiled")
COMPILED_POLICY = "reference"  # the controller's policy name (a learned model's: learned_engine.LEARNED_POLICY)
PAIR = ("p_explore_to_chain", "p_chain_to_explore")
PARAMETERS = PAIR + tuple(f.name for f in dataclasses.fields(ControllerParams))
"""The reference policy's parameters the compiled engine takes: the pair and the unpublished distances and gains."""
POLICY_STREAM = 0xC7B1  # the controller's stream, apart from the env's noise stream of the same seed
BATCH_SIZE = 64
STEPS_PER_CALL = 2000  # control steps per env per call into the compiled loop
if (ek.TURN_LOW, ek.TURN_HIGH) != schemas.SEARCH_TURN_STEPS:
    raise ImportError("evaluation.engine_kernels' turn lengths are out of step with policies.schemas")


def engine_version(engine: str) -> str:
    """The code version stored with a trial of `engine`: the env engine's is `code_version()`."""
    check_engine(engine)
    return code_version() if engine == "env" else f"{code_version()}/engine-compiled-{ENGINE_VERSION}"


def check_engine(engine: str) -> None:
    if engine not in ENGINES:
        raise ValueError(f"engine {engine!r}: expected one of {ENGINES}")


@dataclass(frozen=True)
class EngineTrial:
    """One trial: the reference controller with (P(e->c), P(c->e)) on `setup` from env seed `seed`, or, with
    `learned`, that learned model (the controller's pair and parameters then unused)."""

    setup: Setup
    seed: int
    p_explore_to_chain: float = REFERENCE_DEFAULTS["p_explore_to_chain"]
    p_chain_to_explore: float = REFERENCE_DEFAULTS["p_chain_to_explore"]
    policy_seed: int | None = None  # default: `default_policy_seed(seed)`, as `run_trial`
    time_limit: float = TIME_LIMIT
    sample_times: tuple[float, ...] = ()
    config_overrides: dict[str, Any] = field(default_factory=dict)
    model_params: tuple[tuple[str, float], ...] = ()  # `ControllerParams` fields that differ from the defaults
    learned: PolicySpec | None = None  # a learned model's spec instead of the controller (`evaluation.learned_engine`)

    @property
    def resolved_policy_seed(self) -> int:
        return default_policy_seed(self.seed) if self.policy_seed is None else int(self.policy_seed)


def trial_of(cell: Cell) -> EngineTrial:
    """The engine trial of a sweep cell of the reference policy or of a learned model."""
    from evaluation.learned_engine import LEARNED_POLICY

    params = cell.policy.params
    if cell.policy.name == LEARNED_POLICY:
        return EngineTrial(cell.setup, cell.seed, policy_seed=cell.policy_seed, time_limit=cell.time_limit,
                           sample_times=cell.sample_times, config_overrides=cell.config_overrides,
                           learned=cell.policy)
    if cell.policy.name != COMPILED_POLICY or set(params) - set(PARAMETERS):
        raise ValueError(f"engine 'compiled' runs only the {COMPILED_POLICY!r} policy with parameters "
                         f"{PARAMETERS}, or a learned model ({LEARNED_POLICY}), not {cell.policy.label}")
    return EngineTrial(cell.setup, cell.seed, *(params.get(name, REFERENCE_DEFAULTS[name]) for name in PAIR),
                       policy_seed=cell.policy_seed, time_limit=cell.time_limit, sample_times=cell.sample_times,
                       config_overrides=cell.config_overrides,
                       model_params=tuple(sorted((k, float(v)) for k, v in params.items() if k not in PAIR)))


def run_compiled(trials: Sequence[EngineTrial], batch_size: int = BATCH_SIZE,
                 steps_per_call: int = STEPS_PER_CALL) -> list[TrialResult]:
    """Run the trials in compiled batches; results in the order of `trials`. Bad input raises ValueError first."""
    for name, value in (("batch_size", batch_size), ("steps_per_call", steps_per_call)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ValueError(f"{name} must be a positive int, got {value!r}")
    check_trials(trials)
    groups: dict[tuple[int, str, str], list[int]] = {}
    for index, trial in enumerate(trials):
        model = "" if trial.learned is None else trial.learned.params_json
        groups.setdefault((trial.setup.n_robots, json.dumps(trial.config_overrides, sort_keys=True), model),
                          []).append(index)
    results: list[TrialResult | None] = [None] * len(trials)
    for (n_robots, overrides, model), indices in groups.items():
        config = chainenv.make_config(n_robots=n_robots, prey_distance=None, **json.loads(overrides))
        size = min(batch_size, len(indices))
        if model:
            from evaluation.learned_engine import LearnedRunner

            runner: SlotRunner = LearnedRunner(config, trials[indices[0]].learned, size, steps_per_call)
        else:
            runner = _BatchRunner(config, size, steps_per_call)
        for index, result in runner.run([(i, trials[i]) for i in indices]):
            results[index] = result
    return results  # type: ignore[return-value]


def check_trials(trials: Sequence[EngineTrial]) -> None:
    """Refuse, with a ValueError naming it, the first trial the engine cannot run: every check `run_compiled` makes
    before its first trial starts."""
    checked: dict[tuple, chainenv.ChainEnvConfig | None] = {}  # configs, pairs and models validated so far
    for trial in trials:
        _check_trial(trial, checked)


def _check_trial(trial: EngineTrial, checked: dict[tuple, chainenv.ChainEnvConfig | None]) -> None:
    """Refuse what the engine cannot run, naming it, before any trial starts. `checked` keeps the configs,
    pairs and models validated so far (a sweep's trials share a few), so that each is validated once."""
    if not isinstance(trial, EngineTrial):
        raise ValueError(f"trials must be EngineTrial values, got {type(trial).__name__}")
    if not isinstance(trial.setup, Setup):
        raise ValueError(f"trial setup must be a Setup, got {trial.setup!r}")
    setup_key = (trial.setup, json.dumps(trial.config_overrides, sort_keys=True))
    if setup_key not in checked:
        try:
            checked[setup_key] = chainenv.make_config(n_robots=trial.setup.n_robots,
                                                      prey_distance=trial.setup.prey_distance,
                                                      **trial.config_overrides)
        except (TypeError, ValueError) as error:
            raise ValueError(f"setup {trial.setup.label}: {error}") from None
    config = checked[setup_key]
    if not (0 < trial.time_limit < math.inf):
        raise ValueError(f"time_limit must be a positive finite number of seconds, got {trial.time_limit!r}")
    check_seed(trial.seed)
    check_seed(trial.resolved_policy_seed)
    if trial.learned is None:
        pair_key = ("pair", trial.p_explore_to_chain, trial.p_chain_to_explore)
        if pair_key not in checked:
            ChainController(trial.p_explore_to_chain, trial.p_chain_to_explore)  # probabilities in [0, 1]
            checked[pair_key] = None
    else:
        model_key = ("model", trial.learned.params_json, trial.setup.n_robots, setup_key[1])
        if model_key not in checked:
            from evaluation.learned_engine import check_fits

            check_fits(trial.learned, config)  # the model loads, the engine runs it, its layout is the config's
            checked[model_key] = None
    _sample_steps(trial.sample_times, config.control_dt, trial.time_limit)  # instants inside the trial


class SlotRunner(ABC):
    """One BatchWorld, the measures' batch arrays, and the queue that refills its slots as trials end. A subclass
    gives the policy: `_start` lays a trial out in a slot (`_lay_out`, then the policy's memory and streams) and
    `_advance` runs the compiled loop over the running slots."""

    reports_behaviours = True  # whether the samples carry the policy's behaviour counts (`Sample.behaviours`)

    def __init__(self, config: chainenv.ChainEnvConfig, size: int, steps_per_call: int) -> None:
        self.config = config
        self.steps_per_call = steps_per_call
        self.world = BatchWorld(config, size)
        grid = ExplorationGrid(config)
        self.grid_cells = grid.cells_per_side
        self.geometry = np.array([grid.cell_size, config.half_size])
        hold = TolerantHold(config)
        self.tolerant_limits = np.array([hold.required, hold.longest_step])
        self.status = np.zeros(size, dtype=np.int64)
        self.max_steps = np.zeros(size, dtype=np.int64)
        self.meas: tuple = ()  # the measures' arrays, sized in `run` for the queue's sample instants

    @abstractmethod
    def _start(self, b: int, trial: EngineTrial) -> dict[int, float]:
        """Lay out slot b for `trial` (`_lay_out`) and start its policy; returns its sample steps."""

    @abstractmethod
    def _advance(self) -> None:
        """Advance every running slot by up to `steps_per_call` control steps, setting `status`."""

    def run(self, queue: list[tuple[int, EngineTrial]]) -> list[tuple[int, TrialResult]]:
        size = self.world.size
        samples_width = max(len(_sample_steps(t.sample_times, self.config.control_dt, t.time_limit))
                            for _, t in queue)
        cells = self.grid_cells if samples_width else 1
        self.meas = (np.zeros(size, dtype=np.bool_), np.zeros((size, cells, cells), dtype=np.bool_), self.geometry,
                     np.full((size, max(samples_width, 1)), -1, dtype=np.int64), np.zeros(size, dtype=np.int64),
                     np.zeros((size, max(samples_width, 1), len(ek.SAMPLE_FIELDS))), np.zeros((size, 3)),
                     self.tolerant_limits)
        slots: list[tuple[int, EngineTrial, dict[int, float]] | None] = [None] * size
        wall = np.zeros(size)
        pending = list(reversed(queue))
        results = []
        steps = self.world.field("steps")
        while pending or any(s is not None for s in slots):
            for b in range(size):
                if slots[b] is None and pending:
                    index, trial = pending.pop()
                    slots[b] = (index, trial, self._start(b, trial))
                    wall[b] = 0.0
            before = steps.copy()
            start = time.perf_counter()
            self._advance()
            done = steps - before
            wall += (time.perf_counter() - start) * done / max(int(done.sum()), 1)
            for b in range(size):
                if slots[b] is not None and self.status[b] in (ek.SUCCEEDED, ek.TRUNCATED):
                    index, trial, sample_steps = slots[b]
                    results.append((index, self._result(b, trial, sample_steps, float(wall[b]))))
                    self.status[b] = ek.EMPTY
                    slots[b] = None
        return results

    def _lay_out(self, b: int, trial: EngineTrial) -> dict[int, float]:
        """Lay out slot b's world for `trial` (its env seed), reset its measures and clock; returns its sample
        steps (step -> instant). The policy's part of the start is the subclass's."""
        dt = self.config.control_dt
        self.world.reset_slot(b, trial.seed, trial.setup.prey_distance)
        sample_steps = _sample_steps(trial.sample_times, dt, trial.time_limit)
        on, grid, _, steps, n_samples, _, tolerant, _ = self.meas
        tolerant[b] = (np.nan, -np.inf, np.nan)  # a fresh `TolerantHold`
        on[b] = bool(sample_steps)
        grid[b] = False
        steps[b] = -1
        steps[b, :len(sample_steps)] = sorted(sample_steps)
        n_samples[b] = 0
        self.max_steps[b] = math.ceil(trial.time_limit / dt - 1e-9)
        self.status[b] = ek.RUNNING
        return sample_steps

    def _result(self, b: int, trial: EngineTrial, sample_steps: dict[int, float], wall_time: float) -> TrialResult:
        f = self.world.field
        success = bool(self.status[b] == ek.SUCCEEDED)
        steps = int(f("steps")[b])
        first = float(f("first_path_time")[b])
        tolerant = float(self.meas[6][b, 2])
        rows = self.meas[5][b, :self.meas[4][b]]
        instants = [sample_steps[s] for s in sorted(sample_steps)]
        samples = tuple(Sample(time=instant, exploration=float(r[0]), chain_robots=int(r[1]), chain_reach=float(r[2]),
                               n_chains=int(r[3]),
                               behaviours=tuple(int(x) for x in r[4:8]) if self.reports_behaviours else None)
                        for instant, r in zip(instants, rows))
        return TrialResult(setup=trial.setup, seed=trial.seed, policy_seed=trial.resolved_policy_seed,
                           time_limit=float(trial.time_limit), success=success,
                           completion_time=float(f("completion_time")[b]) if success else None,
                           first_path_time=None if math.isnan(first) else first,
                           path_robots=tuple(int(r) for r in f("path")[b, :f("path_length")[b]]) if success else None,
                           steps=steps, sim_time=round(steps * self.config.control_dt, 9), samples=samples,
                           wall_time=wall_time, tolerant_completion_time=None if math.isnan(tolerant) else tolerant)


class _BatchRunner(SlotRunner):
    """The reference controller's slots: its kernels' memory and constants per slot, its own policy stream."""

    def __init__(self, config: chainenv.ChainEnvConfig, size: int, steps_per_call: int) -> None:
        super().__init__(config, size, steps_per_call)
        n = config.n_robots
        layout = self.world.layout
        self._controllers: dict[tuple, np.ndarray] = {}
        self.ctrl = (np.zeros((size, n), dtype=np.int64), np.zeros((size, n), dtype=np.int64),
                     np.zeros((size, n), dtype=np.bool_), np.zeros((size, n)), np.zeros((size, n), dtype=np.int64),
                     np.zeros((size, n)), np.zeros((size, len(CONSTANT_NAMES))),
                     np.zeros((size, 4), dtype=np.uint64), layout.front_ir, layout.ir_directions,
                     np.zeros((size, n), dtype=np.int64))
        self.work = (np.zeros(n), np.zeros(n), np.zeros(n, dtype=np.int64), np.zeros(n),
                     np.zeros((n, 6), dtype=np.float32), np.zeros((n, 2)))

    def _constants(self, p_explore: float, p_chain: float,
                   model_params: tuple[tuple[str, float], ...] = ()) -> np.ndarray:
        """The controller kernels' constants for a parameter set, as `ChainController` builds them."""
        key = (p_explore, p_chain, model_params)
        if key not in self._controllers:
            self._controllers[key] = ChainController(p_explore, p_chain, layout=self.world.layout,
                                                     **dict(model_params))._kernel_constants
        return self._controllers[key]

    def _start(self, b: int, trial: EngineTrial) -> dict[int, float]:
        """Lay out slot b for `trial`, seed the controller's stream, reset its memory; returns the sample steps."""
        sample_steps = self._lay_out(b, trial)
        self.ctrl[6][b] = self._constants(trial.p_explore_to_chain, trial.p_chain_to_explore, trial.model_params)
        self.ctrl[7][b] = stream_state(trial.resolved_policy_seed, POLICY_STREAM)
        w = self.world
        ek.begin(w.arrays, b, w.params, w.ir_offsets, w.high, w.obs, w.sense, self.ctrl, self.meas)
        return sample_steps

    def _advance(self) -> None:
        w = self.world
        ek.run(w.arrays, w.params, w.ir_offsets, w.high, w.obs, w.sense, w.physics, self.ctrl, self.meas,
               self.work, self.status, self.max_steps, self.steps_per_call)
