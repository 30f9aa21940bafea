"""`python -m evaluation race`: F-Race (Birattari et al. 2002) over candidate policies, on a results DB.

All alive candidates run the same block of instances (an instance is a (setup, seed) trial); after each block, from
`first_test` instances on, the Friedman test on the per-instance ranks (the paper's order: a success beats a failure,
faster beats slower; failures tie last) and, if it rejects, Conover's post-hoc drop every candidate significantly
worse than the best. The race ends with one candidate or when the instances run out. Every trial goes through a
sweep into the DB, so an interrupted race resumes: the rerun replays the same decisions from the stored trials.
`confirm` then reruns a race's leaders on fresh seeds (the paper's Fig. 5 is the top 3 per setup), so the winners are
not judged on the instances that picked them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from evaluation.paper import format_seconds, rate_text
from evaluation.policies import PolicySpec, resolve_spec
from evaluation.setups import Setup, prob_label
from evaluation.stats import friedman_survivors
from evaluation.store import Store
from evaluation.sweep import Backend, Cell, make_cells, run_sweep
from evaluation.engine import check_engine, engine_version
from evaluation.trial import code_version
from policies.atomic import write_text_atomic

Instance = tuple[Setup, int]


@dataclass
class Confirmation:
    """A race's leaders rerun on instances the race never saw."""

    leaders: list[int]  # candidate indices, in race order
    instances: list[Instance]
    costs: np.ndarray  # (instances, leaders): completion time, inf = failed

    def ranking(self) -> list[int]:
        """Positions in `leaders`, best first by the paper's order over the confirmation instances."""
        return sorted(range(len(self.leaders)), key=lambda k: _order_key(self.costs[:, k]))


@dataclass
class RaceResult:
    """The outcome of one race: who survived, when the others were dropped, what it cost."""

    name: str
    candidates: list[PolicySpec]
    instances: list[Instance]
    costs: np.ndarray  # (instances run, candidates): completion time, inf = failed, nan = not run (dropped)
    dropped_at: dict[int, int] = field(default_factory=dict)  # candidate index -> instances run when dropped
    log: list[str] = field(default_factory=list)
    confirmation: Confirmation | None = None

    @property
    def survivors(self) -> list[int]:
        return [j for j in range(len(self.candidates)) if j not in self.dropped_at]

    @property
    def trials_run(self) -> int:
        return int(np.count_nonzero(~np.isnan(self.costs)))

    def ranking(self) -> list[int]:
        """Candidates by the paper's order over the instances each ran: success rate, then median completion;
        survivors first, then the dropped, the later dropped first."""
        def key(j: int) -> tuple[float, float]:
            return _order_key(self.costs[:, j])
        return sorted(self.survivors, key=key) + sorted(self.dropped_at, key=lambda j: (-self.dropped_at[j], key(j)))


def _order_key(costs: np.ndarray) -> tuple[float, float]:
    """The paper's order over one candidate's costs (nan = not run): higher success rate, then lower median."""
    ran = costs[~np.isnan(costs)]
    times = ran[np.isfinite(ran)]
    rate = len(times) / len(ran) if len(ran) else 0.0
    return -rate, float(np.median(times)) if len(times) else math.inf


def race(name: str, candidates: list[PolicySpec], instances: list[Instance], store: Store, time_limit: float,
         block: int = 5, first_test: int = 10, alpha: float = 0.05, workers: int | None = None,
         backend: Backend | None = None, progress: bool = True, engine: str = "env",
         config_overrides: dict[str, Any] | None = None) -> RaceResult:
    """Race `candidates` over `instances` in blocks of `block`, storing every trial in `store`; `engine` 'compiled'
    runs the trials in the batched engine (the reference policy and learned models); `config_overrides` apply to
    every trial."""
    if block < 1 or first_test < 2:
        raise ValueError(f"race block = {block} and first_test = {first_test}: need block >= 1, first_test >= 2")
    candidates = [resolve_spec(c) for c in candidates]
    if len({c.label for c in candidates}) != len(candidates):
        raise ValueError("race candidates must differ; the same candidate is listed twice")
    check_engine(engine)
    result = RaceResult(name, candidates, list(instances), np.full((0, len(candidates)), np.nan))
    for start in range(0, len(instances), block):
        chunk = instances[start:start + block]
        alive = result.survivors
        costs = np.full((len(chunk), len(candidates)), np.nan)
        costs[:, alive] = _run_costs(name, [candidates[j] for j in alive], chunk, store, time_limit, workers,
                                     backend, engine, config_overrides)
        result.costs = np.vstack([result.costs, costs])
        ran = len(result.costs)
        note = f"{name}: {ran} instances, {len(alive)} alive"
        if ran >= first_test and len(alive) > 1:
            keep, p = friedman_survivors(result.costs[:, alive], alpha)
            for j, kept in zip(alive, keep):
                if not kept:
                    result.dropped_at[j] = ran
            note += f", Friedman p = {p:.3g}, {int(np.count_nonzero(~keep))} dropped"
        result.log.append(note)
        if progress:
            print(note, flush=True)
        if len(result.survivors) == 1:
            break
    return result


def confirm(result: RaceResult, seeds: list[int], store: Store, time_limit: float, top: int = 3,
            workers: int | None = None, backend: Backend | None = None, engine: str = "env",
            config_overrides: dict[str, Any] | None = None) -> Confirmation:
    """Run the race's `top` leaders (`RaceResult.ranking`) on every setup of its instances with `seeds`, which
    must be new to the race; sets and returns `result.confirmation`. Stored trials are reused, so it resumes."""
    if top < 1:
        raise ValueError(f"confirm top = {top}: need at least 1")
    raced = {seed for _, seed in result.instances}
    if reused := sorted(raced.intersection(seeds)):
        raise ValueError(f"confirm seeds {reused[0]}..{reused[-1]} ({len(reused)} of them) were raced on; "
                         "confirmation needs fresh seeds")
    setups = list(dict.fromkeys(setup for setup, _ in result.instances))
    instances = [(setup, seed) for seed in seeds for setup in setups]
    leaders = result.ranking()[:top]
    costs = _run_costs(f"{result.name} (confirmation)", [result.candidates[j] for j in leaders], instances, store,
                       time_limit, workers, backend, engine, config_overrides)
    result.confirmation = Confirmation(leaders, instances, costs)
    return result.confirmation


def _run_costs(name: str, policies: list[PolicySpec], instances: list[Instance], store: Store, time_limit: float,
               workers: int | None, backend: Backend | None, engine: str,
               config_overrides: dict[str, Any] | None) -> np.ndarray:
    """Every policy on every instance through a sweep into `store`: (instances, policies) completion times, inf
    where the trial failed to form a path."""
    version = engine_version(engine)
    cells = {(i, j): _cell(policy, setup, seed, time_limit, config_overrides or {})
             for i, (setup, seed) in enumerate(instances) for j, policy in enumerate(policies)}
    run_sweep(list(cells.values()), store, workers=workers, backend=backend, progress=False, engine=engine)
    rows = store.trials_by_key(cell.key(version).text for cell in cells.values())
    costs = np.full((len(instances), len(policies)), np.nan)
    for (i, j), cell in cells.items():
        row = rows.get(cell.key(version).text)
        if row is None or row["status"] != "ok":
            raise RuntimeError(f"race {name}: trial {policies[j].label} on {instances[i][0].label} seed "
                               f"{instances[i][1]} failed ({row and row['error']}); fix it and rerun")
        costs[i, j] = float(row["completion_time"]) if row["success"] else math.inf
    return costs


def _cell(policy: PolicySpec, setup: Setup, seed: int, time_limit: float, overrides: dict[str, Any]) -> Cell:
    (cell,) = make_cells([policy], [setup], [seed], time_limit, config_overrides=overrides)
    return cell


def markdown(results: list[RaceResult], time_limit: float, alpha: float, top: int = 3) -> str:
    """Each race's leaders, its survivors and dropped candidates, and the cost against running every trial."""
    lines = [f"# Races (F-Race, alpha {alpha:g}, {time_limit:,.0f} s trials, code {code_version()})", ""]
    total = sum(r.trials_run for r in results)
    full = sum(len(r.candidates) * len(r.instances) for r in results)
    lines += [f"Trials run: {total:,} of the {full:,} that running every candidate on every instance would take "
              f"({100 * total / full:.1f} %).", ""]
    lines += _confirmed_summary([r for r in results if r.confirmation is not None])
    for r in results:
        lines += [f"## {r.name}", "", f"{len(r.instances)} instances available, {len(r.costs)} run; "
                  f"{len(r.survivors)} of {len(r.candidates)} candidates survive.", "",
                  "| rank | candidate | status | trials | success [95 % CI] | median completion (s) |",
                  "|---|---|---|---|---|---|"]
        for rank, j in enumerate(r.ranking(), start=1):
            ran = r.costs[:, j][~np.isnan(r.costs[:, j])]
            status = "alive" if j not in r.dropped_at else f"dropped after {r.dropped_at[j]}"
            rate, median = _rate_and_median(ran)
            mark = "**" if rank <= top and j not in r.dropped_at else ""
            label = f"{mark}{candidate_label(r.candidates[j])}{mark}"
            lines.append(f"| {rank} | {label} | {status} | {len(ran)} | {rate} | {median} |")
        lines += ["", "Progress: " + "; ".join(r.log), ""]
        if r.confirmation is not None:
            lines += _confirmation_table(r)
    return "\n".join(lines) + "\n"


def _confirmed_summary(results: list[RaceResult]) -> list[str]:
    """Fig. 5 as a table: each race's confirmed leaders, best first by their confirmation trials."""
    if not results:
        return []
    lines = ["## Confirmed leaders (Fig. 5)", "",
             "Each race's leaders rerun on fresh seeds, best first by success, then median completion; each cell: "
             "pair, success [95 % CI], median completion (s).", "",
             "| race | first | second | third |", "|---|---|---|---|"]
    for r in results:
        c = r.confirmation
        cells = [f"{candidate_label(r.candidates[c.leaders[k]])} {', '.join(_rate_and_median(c.costs[:, k]))}"
                 for k in c.ranking()]
        lines.append(f"| {r.name} | " + " | ".join((cells + ["—"] * 3)[:3]) + " |")
    return lines + [""]


def _confirmation_table(r: RaceResult) -> list[str]:
    c = r.confirmation
    seeds = sorted({seed for _, seed in c.instances})
    lines = [f"Confirmed on {len(c.instances)} fresh instances (seeds {seeds[0]}-{seeds[-1]}):", "",
             "| rank | candidate | race rank | success [95 % CI] | median completion (s) |", "|---|---|---|---|---|"]
    race_rank = {j: rank for rank, j in enumerate(r.ranking(), start=1)}
    for rank, k in enumerate(c.ranking(), start=1):
        j = c.leaders[k]
        rate, median = _rate_and_median(c.costs[:, k])
        lines.append(f"| {rank} | {candidate_label(r.candidates[j])} | {race_rank[j]} | {rate} | {median} |")
    return lines + [""]


def _rate_and_median(costs: np.ndarray) -> tuple[str, str]:
    """Success rate with its interval and median completion ('—' without a success) of one leader's costs."""
    times = costs[np.isfinite(costs)]
    return rate_text(len(times), len(costs)), format_seconds(float(np.median(times))) if len(times) else "—"


def candidate_label(spec: PolicySpec) -> str:
    """'(2^-3, 2^-8)' for a pair of the grid plus any other parameters, else the spec's label."""
    params = dict(spec.params)
    pe, pc = params.pop("p_explore_to_chain", None), params.pop("p_chain_to_explore", None)
    if pe is None or pc is None:
        return spec.label
    rest = ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in sorted(params.items()))
    return f"({prob_label(pe)}, {prob_label(pc)})" + (f" {rest}" if rest else "")


def write_race(results: list[RaceResult], out: Path, time_limit: float, alpha: float) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    return write_text_atomic(out / "race.md", markdown(results, time_limit, alpha))
