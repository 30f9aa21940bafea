"""Sweeps: the cells of a grid (policy spec x setup x seed), run in-process, on a process pool or as Ray tasks.

Every runner stores each result as it arrives, so an interrupted sweep loses only the trials in flight, and a rerun
skips what is stored. A trial that raises becomes a failed row and the sweep goes on. Workers are started with
'spawn' (fresh interpreters, like Ray's), so a policy must come from the registry module or from an importable
'package.module.attribute' factory.
"""

from __future__ import annotations

import multiprocessing
import os
import time
import traceback
from collections import deque
from collections.abc import Iterable
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from typing import Any, Protocol

from tqdm import tqdm

import chainenv

from evaluation.policies import PolicySpec, PolicyUnavailable, make_policy, resolve_spec
from evaluation.setups import Setup
from evaluation.store import Store, TrialKey, config_json
from evaluation.trial import TrialResult, code_version, run_trial
from policies.protocol import default_policy_seed

MAX_ATTEMPTS = 2  # a cell whose worker process died is tried this often before it is stored as failed


class SweepError(RuntimeError):
    """The sweep cannot start (a policy that cannot be built, Ray missing)."""


@dataclass(frozen=True)
class Cell:
    """One trial to run: what `run_trial` takes, as a picklable value."""

    policy: PolicySpec
    setup: Setup
    seed: int
    time_limit: float
    sample_times: tuple[float, ...] = ()
    config_overrides: dict[str, Any] = field(default_factory=dict)

    @property
    def policy_seed(self) -> int:
        return default_policy_seed(self.seed)

    def key(self, version: str) -> TrialKey:
        return TrialKey(policy=self.policy.name, params=self.policy.params_json, setup=self.setup, seed=self.seed,
                        policy_seed=self.policy_seed, time_limit=float(self.time_limit),
                        config=config_json(self.config_overrides), code_version=version)


def check_distinct(specs: list[PolicySpec]) -> None:
    """Refuse, naming both, two specs that are one policy once their defaults are filled in (`resolve_spec`): they
    share every stored trial, so a comparison would count that policy's trials twice."""
    seen: dict[str, str] = {}
    for spec in specs:
        resolved = resolve_spec(spec)
        key = resolved.name + resolved.params_json
        if key in seen:
            raise ValueError(f"{seen[key]!r} and {spec.label!r} are the same policy, {resolved.label}: give it once")
        seen[key] = spec.label


def make_cells(policies: Iterable[PolicySpec], setups: Iterable[Setup], seeds: Iterable[int], time_limit: float,
               sample_times: Iterable[float] = (), config_overrides: dict[str, Any] | None = None) -> list[Cell]:
    """Every (policy, setup, seed) combination, policies outermost, with registered defaults filled in."""
    setups, seeds, times = list(setups), list(seeds), tuple(sample_times)
    return [Cell(resolve_spec(p), s, seed, float(time_limit), times, dict(config_overrides or {}))
            for p in policies for s in setups for seed in seeds]


@dataclass(frozen=True)
class Outcome:
    """What a worker sends back: a result, or the error that stopped the trial."""

    result: TrialResult | None
    error: str | None
    wall_time: float
    code_version: str
    lost: bool = False  # the worker process died; the cell may be tried again


def execute_cell(cell: Cell) -> Outcome:
    """Run one cell where the worker is; any exception becomes an error outcome instead of ending the sweep."""
    start = time.perf_counter()
    try:
        result = run_trial(cell.policy, cell.setup, cell.seed, policy_seed=cell.policy_seed,
                           time_limit=cell.time_limit, sample_times=cell.sample_times,
                           config_overrides=cell.config_overrides)
        return Outcome(result, None, result.wall_time, code_version())
    except Exception as error:  # noqa: BLE001 - a failed cell is data, the sweep goes on
        text = "".join(traceback.format_exception_only(error)).strip()
        where = traceback.extract_tb(error.__traceback__)[-1]
        return Outcome(None, f"{text} (at {where.filename}:{where.lineno})", time.perf_counter() - start,
                       code_version())


@dataclass(frozen=True)
class Batch:
    """Cells run together by the compiled engine (`--engine compiled`)."""

    cells: tuple[Cell, ...]


ENGINE_BATCH = 32
"""Cells per Batch: enough to keep the compiled loop busy, few enough that an interrupted sweep loses little."""


def execute_batch(batch: Batch) -> list[Outcome]:
    """Run a batch's cells in the compiled engine; an exception becomes an error outcome for each of them."""
    from evaluation.engine import engine_version, run_compiled, trial_of

    start = time.perf_counter()
    version = engine_version("compiled")
    try:
        results = run_compiled([trial_of(cell) for cell in batch.cells])
    except Exception as error:  # noqa: BLE001 - failed cells are data, the sweep goes on
        text = "".join(traceback.format_exception_only(error)).strip()
        return [Outcome(None, text, time.perf_counter() - start, version)] * len(batch.cells)
    return [Outcome(r, None, r.wall_time, version) for r in results]


def execute_unit(unit: Cell | Batch) -> Outcome | list[Outcome]:
    """What a backend runs: a cell on the env engine, or a batch on the compiled engine."""
    return execute_batch(unit) if isinstance(unit, Batch) else execute_cell(unit)


class Backend(Protocol):
    capacity: int

    def submit(self, unit: Cell | Batch) -> Any: ...

    def wait(self, handles: list[Any]) -> list[tuple[Any, Outcome | list[Outcome]]]: ...

    def close(self) -> None: ...


class SerialBackend:
    """Runs cells in this process, one at a time (workers = 1)."""

    capacity = 1

    def __init__(self) -> None:
        self._cells: dict[int, Cell] = {}

    def submit(self, unit: Cell | Batch) -> int:
        handle = len(self._cells)
        self._cells[handle] = unit
        return handle

    def wait(self, handles: list[int]) -> list[tuple[int, Outcome | list[Outcome]]]:
        return [(handles[0], execute_unit(self._cells.pop(handles[0])))]

    def close(self) -> None:
        self._cells.clear()


class PoolBackend:
    """A spawn-started process pool; a pool broken by a dying worker is replaced and its cells reported lost.

    A worker can die between two calls, so `submit` may find the pool broken: it replaces the pool there too, and the
    cells still in flight on the old pool come back from `wait` as lost (failed with BrokenProcessPool, or
    cancelled when the old pool was shut down), to be retried.
    """

    def __init__(self, workers: int) -> None:
        self.workers = workers
        self.capacity = 2 * workers
        self._pool = self._new_pool()
        self._pool_of: dict[Future, ProcessPoolExecutor] = {}

    def _new_pool(self) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(self.workers, mp_context=multiprocessing.get_context("spawn"))

    def _replace_pool(self) -> None:
        self._pool.shutdown(wait=False, cancel_futures=True)
        self._pool = self._new_pool()

    def submit(self, unit: Cell | Batch) -> Future:
        try:
            future = self._pool.submit(execute_unit, unit)
        except BrokenProcessPool:  # a worker died since the last wait
            self._replace_pool()
            future = self._pool.submit(execute_unit, unit)
        self._pool_of[future] = self._pool
        return future

    def wait(self, handles: list[Future]) -> list[tuple[Future, Outcome | list[Outcome]]]:
        done, _ = wait(handles, return_when=FIRST_COMPLETED)
        outcomes = []
        current_pool_broken = False
        for future in done:
            pool = self._pool_of.pop(future, None)
            error = BrokenProcessPool("cancelled with its broken pool") if future.cancelled() else future.exception()
            if isinstance(error, BrokenProcessPool):
                outcomes.append((future, Outcome(None, f"worker process died: {error}", 0.0, code_version(),
                                                 lost=True)))
                current_pool_broken |= pool is self._pool
            else:
                outcomes.append((future, future.result() if error is None else
                                 Outcome(None, repr(error), 0.0, code_version())))
        if current_pool_broken:
            self._replace_pool()
        return outcomes

    def close(self) -> None:
        self._pool.shutdown(wait=False, cancel_futures=True)
        self._pool_of.clear()


def run_sweep(cells: list[Cell], store: Store, workers: int | None = None, backend: Backend | None = None,
              progress: bool = True, version: str | None = None, engine: str = "env") -> dict[str, int]:
    """Run the cells not yet stored under `version` (default: the engine's code version, `engine_version`);
    returns counts of 'skipped', 'ok', 'failed' and 'successes' of this run. Default workers: one per core; 1 runs
    in this process. engine 'compiled' runs the cells in batches of the compiled engine (the reference policy and
    learned models)."""
    from evaluation.engine import check_engine, engine_version

    check_engine(engine)
    expected = engine_version(engine)
    version = version or expected
    if engine == "compiled":
        check_compiled_policies(c.policy for c in cells)
    check_policies(c.policy for c in cells)
    check_setups(cells)
    if engine == "compiled":
        check_compiled_cells(cells)
    store.check_code_version(version)
    done = store.done_keys()
    pending: dict[str, Cell] = {}
    for cell in cells:
        key = cell.key(version).text
        if key not in done:
            pending.setdefault(key, cell)
    counts = {"skipped": len({c.key(version).text for c in cells}) - len(pending), "ok": 0, "failed": 0,
              "successes": 0}
    if not pending:
        return counts
    workers = workers or os.cpu_count() or 1
    backend = backend or (SerialBackend() if workers == 1 else PoolBackend(workers))
    bar = tqdm(total=counts["skipped"] + len(pending), initial=counts["skipped"], unit="trial",
               disable=not progress, dynamic_ncols=True)
    try:
        cells = list(pending.values())
        units = cells if engine == "env" else [Batch(tuple(cells[i:i + ENGINE_BATCH]))
                                               for i in range(0, len(cells), ENGINE_BATCH)]
        _drive(backend, deque((u, 1) for u in units), store, version, expected, counts, bar)
    finally:
        backend.close()
        bar.close()
    return counts


def _drive(backend: Backend, queue: deque, store: Store, version: str, expected: str, counts: dict[str, int],
           bar: tqdm) -> None:
    """Keep the backend busy, store each outcome as it arrives, retry units whose worker died. A unit is a cell
    (one outcome) or a batch (one outcome per cell, or one for all when its worker died)."""
    in_flight: dict[Any, tuple[Cell | Batch, int]] = {}
    while queue or in_flight:
        while queue and len(in_flight) < backend.capacity:
            unit, attempt = queue.popleft()
            in_flight[backend.submit(unit)] = (unit, attempt)
        for handle, outcomes in backend.wait(list(in_flight)):
            unit, attempt = in_flight.pop(handle)
            cells = unit.cells if isinstance(unit, Batch) else (unit,)
            outcomes = outcomes if isinstance(outcomes, list) else [outcomes] * len(cells)
            if outcomes[0].lost and attempt < MAX_ATTEMPTS:
                queue.append((unit, attempt + 1))
                continue
            for cell, outcome in zip(cells, outcomes):
                _store(cell, outcome, store, version, expected, counts, bar)


def _store(cell: Cell, outcome: Outcome, store: Store, version: str, expected: str, counts: dict[str, int],
           bar: tqdm) -> None:
    """Store one cell's outcome under `version`: its result, or a failure (also when the worker's code differs)."""
    key = cell.key(version)
    error = outcome.error
    if outcome.result is not None and outcome.code_version != expected:
        error = f"worker runs code version {outcome.code_version}, this sweep {expected}"
    if error is None:
        store.add_result(key, outcome.result)
        counts["ok"] += 1
        counts["successes"] += int(outcome.result.success)
    else:
        store.add_failure(key, error, outcome.wall_time)
        counts["failed"] += 1
    bar.update(1)
    bar.set_postfix(successes=f"{counts['successes']}/{counts['ok']}", failed=counts["failed"])


def check_setups(cells: Iterable[Cell]) -> None:
    """Validate each distinct (setup, config overrides, time limit) here, so that a setup the env refuses stops the
    sweep before it starts instead of filling the database with failed rows."""
    seen = set()
    for cell in cells:
        marker = (cell.setup, config_json(cell.config_overrides), cell.time_limit)
        if marker in seen:
            continue
        seen.add(marker)
        if not 0 < cell.time_limit < float("inf"):
            raise SweepError(f"time limit {cell.time_limit!r}: must be a positive finite number of seconds")
        try:
            chainenv.make_config(n_robots=cell.setup.n_robots, prey_distance=cell.setup.prey_distance,
                                 **cell.config_overrides)
        except ValueError as error:
            raise SweepError(f"setup {cell.setup.label}: {error}") from error


def check_compiled_policies(specs: Iterable[PolicySpec]) -> None:
    """The compiled engine runs the reference controller and learned models only: refuse any other policy by name."""
    from evaluation.engine import COMPILED_POLICY, PARAMETERS
    from evaluation.learned_engine import LEARNED_POLICY

    others = sorted({spec.label for spec in specs if spec.name != LEARNED_POLICY
                     and (spec.name != COMPILED_POLICY or set(spec.params) - set(PARAMETERS))})
    if others:
        raise SweepError(f"engine 'compiled' runs only the {COMPILED_POLICY!r} policy with parameters "
                         f"{', '.join(PARAMETERS)}, or a learned model ({LEARNED_POLICY}:path=...,digest=...), not "
                         f"{', '.join(others)}; use --engine env for it")


def check_compiled_cells(cells: list[Cell]) -> None:
    """Every check the compiled engine makes before a trial starts (a learned model's digest, file, kind and
    observation layout against each setup's config), here, so that a bad cell stops the sweep before it starts."""
    from evaluation.engine import check_trials, trial_of

    try:
        check_trials([trial_of(cell) for cell in cells])
    except ValueError as error:
        raise SweepError(str(error)) from None


def check_policies(specs: Iterable[PolicySpec]) -> None:
    """Build each distinct policy once here, so that a policy that cannot exist stops the sweep before it starts."""
    seen = set()
    for spec in specs:
        if (spec.name, spec.params_json) not in seen:
            seen.add((spec.name, spec.params_json))
            try:
                make_policy(spec, seed=0)
            except PolicyUnavailable:
                raise
            except Exception as error:  # noqa: BLE001 - bad parameters: say which policy, not a traceback
                raise SweepError(f"policy {spec.label} cannot be built: {type(error).__name__}: {error}") from error
