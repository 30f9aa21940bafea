"""One trial: a policy on a setup from a seed until success or the time limit, measured from the world (SPEC 6)."""

from __future__ import annotations

import hashlib
import math
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import chainenv
from evaluation.measures import ExplorationGrid, TolerantHold, behaviour_counts, chain_measures
from evaluation.policies import ArrayPolicy, Policy, PolicySpec, make_policy
from evaluation.setups import TIME_LIMIT, Setup
from policies.protocol import default_policy_seed, steps_for

BEHAVIOURS = ("search", "explore", "chain", "finished")
_ROOT = Path(__file__).resolve().parent.parent
TRIAL_CODE = ("chainenv", "policies", "evaluation/trial.py", "evaluation/measures.py", "evaluation/policies.py",
              "evaluation/setups.py", "evaluation/engine.py", "evaluation/engine_kernels.py",
              "evaluation/engine_physics.py", "evaluation/learned_engine.py")
"""The sources that decide what a trial records: the env, the policies, the trial loop and its measures, and the
compiled engine."""


def source_digest(root: Path) -> str:
    """SHA-256 (first 12 hex digits) over the paths and bytes of every `TRIAL_CODE` source under `root`, sorted.

    Any edit to the env, a controller or the measures changes it, so trials of two versions of the code never
    share a key and a sweep or report refuses to mix them. A learned model is pinned by its own file digest in its
    spec (`policies.learned`)."""
    files: list[Path] = []
    for entry in TRIAL_CODE:
        path = root / entry
        files += sorted(path.rglob("*.py")) if path.is_dir() else [path]
    digest = hashlib.sha256()
    for path in sorted(files):
        digest.update(path.relative_to(root).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()[:12]


def code_digest() -> str:
    """`source_digest` of the code this process runs, taken when this module was imported (with the env), so that
    an edit made while a long run goes on cannot relabel the trials of the code it had loaded."""
    return _CODE_DIGEST


_CODE_DIGEST = source_digest(_ROOT)


def code_version() -> str:
    """The version stored with every trial: the package's version and the digest of the code that ran it."""
    return f"chainenv-{chainenv.__version__}/code-{code_digest()}"


@dataclass(frozen=True)
class Sample:
    """The measures at one instant; `behaviours` (robots per behaviour) is policy-reported, None if not reported."""

    time: float  # seconds, the requested instant
    exploration: float  # share of the arena explored so far, [0, 1]
    chain_robots: int
    chain_reach: float  # metres
    n_chains: int
    behaviours: tuple[int, ...] | None = None  # counts in BEHAVIOURS order


@dataclass(frozen=True)
class TrialResult:
    """What a trial gave. Times are simulated seconds; `wall_time` is the only field that differs between reruns."""

    setup: Setup
    seed: int
    policy_seed: int
    time_limit: float
    success: bool
    completion_time: float | None  # when the path that held 100 s was first established
    first_path_time: float | None
    path_robots: tuple[int, ...] | None  # the path at success
    steps: int
    sim_time: float
    samples: tuple[Sample, ...] = ()  # instants the trial reached (it stops at success)
    wall_time: float = 0.0
    tolerant_completion_time: float | None = None  # under the tolerant path test (`measures.TolerantHold`)

    @property
    def tolerant_success(self) -> bool:
        """Success under the tolerant path test (implied by strict success)."""
        return self.tolerant_completion_time is not None

    @property
    def normalised_completion_time(self) -> float | None:
        """Completion time x N (Fig. 7b): robot-seconds spent until completion."""
        return None if self.completion_time is None else self.completion_time * self.setup.n_robots


def run_trial(policy: PolicySpec | Policy, setup: Setup, seed: int, policy_seed: int | None = None,
              time_limit: float | None = None, sample_times: Iterable[float] | None = None,
              config_overrides: dict[str, Any] | None = None,
              observer: Callable[[chainenv.ChainEnv, Policy], None] | None = None) -> TrialResult:
    """Run `policy` (a spec, or a ready object) on `setup` with env seed `seed`; sample measures at `sample_times`.

    A policy with `act_array` (`ArrayPolicy`, such as the reference controller) is driven through the env's array
    path (`ChainEnv.step_array`), any other through its dict API; both give the same trial.

    `observer(env, policy)`, if given, is called after reset and after every step (for diagnostics that read the
    world, such as `evaluation.failures`); it must not change either."""
    start = time.perf_counter()
    time_limit = TIME_LIMIT if time_limit is None else float(time_limit)
    if not (0 < time_limit < math.inf):
        raise ValueError(f"time_limit must be a positive finite number of seconds, got {time_limit!r}")
    policy_seed = default_policy_seed(seed) if policy_seed is None else int(policy_seed)
    config = chainenv.make_config(n_robots=setup.n_robots, prey_distance=setup.prey_distance,
                                  **(config_overrides or {}))
    max_cycles = steps_for(time_limit, config.control_dt)
    env = chainenv.parallel_env(config.replace(max_cycles=max_cycles))
    sample_steps = _sample_steps(sample_times or (), config.control_dt, time_limit)
    if isinstance(policy, PolicySpec):
        policy = make_policy(policy, seed=policy_seed)
    arrays = isinstance(policy, ArrayPolicy)  # then through the env's array path, without the dicts
    if arrays:
        observations, info = env.reset_array(seed=seed)
    else:
        observations, infos = env.reset(seed=seed)
        info = infos[env.possible_agents[0]]  # the same for every robot
    policy.reset(list(env.possible_agents), policy_seed)
    grid = ExplorationGrid(config) if sample_steps else None
    tolerant = TolerantHold(config)
    samples: list[Sample] = []
    terminated = False
    step = 0
    while True:
        if observer is not None:
            observer(env, policy)
        if grid is not None:
            grid.update(env.world_state)
            if step in sample_steps:
                samples.append(_sample(sample_steps[step], grid, env, policy))
        tolerant.update(info["time"], info["path"])
        if not env.agents:
            break
        if arrays:
            observations, _, terminated, _, info = env.step_array(policy.act_array(observations))
        else:
            observations, _, terminations, _, infos = env.step(policy.act(observations))
            terminated = any(terminations.values())
            info = infos[env.possible_agents[0]]  # the same for every robot
        step += 1
    return TrialResult(setup=setup, seed=seed, policy_seed=policy_seed, time_limit=time_limit, success=terminated,
                       completion_time=chainenv.reached(info["completion_time"]) if terminated else None,
                       first_path_time=chainenv.reached(info["first_path_time"]),
                       path_robots=chainenv.path_of(info["path_robots"]) if terminated else None,
                       steps=step, sim_time=round(step * config.control_dt, 9), samples=tuple(samples),
                       wall_time=time.perf_counter() - start, tolerant_completion_time=tolerant.completion_time)


def _sample_steps(times: Iterable[float], dt: float, time_limit: float) -> dict[int, float]:
    """Control step -> requested instant; an instant is measured at the step nearest to it."""
    steps: dict[int, float] = {}
    for t in sorted(set(float(t) for t in times)):
        if not 0 <= t <= time_limit + 1e-9:
            raise ValueError(f"sample time {t:g} s lies outside the trial (0 to {time_limit:g} s)")
        steps[round(t / dt)] = t
    return steps


def _sample(instant: float, grid: ExplorationGrid, env: chainenv.ChainEnv, policy: Policy) -> Sample:
    chain = chain_measures(env.chain_analysis)
    return Sample(time=instant, exploration=grid.rate, chain_robots=chain.robots, chain_reach=chain.reach,
                  n_chains=chain.n_chains, behaviours=behaviour_counts(getattr(policy, "behaviours", None)))
