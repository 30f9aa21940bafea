"""`python -m evaluation race`: F-Race (Birattari et al. 2002) over candidate policies, on a results DB.

All alive candidates run the same block of instances (an instance is a (setup, seed) trial); after each block, from
`first_test` instances on, the Friedman test on the per-instance ranks (the paper's order: a success beats a failure,
faster beats slower; failures tie last) and, if it rejects, Conover's post-hoc drop every candidate significantly
worse than the best. The race ends with one candidate or when the instances run out. Every trial goes through a
sweep into the DB, so an interrupted race resumes: the rerun replays the same decisions from the stored trials.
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
from evaluation.engine import engine_version
from evaluation.trial import code_version
from policies.atomic import write_text_atomic

Instance = tuple[Setup, int]


@dataclass
class RaceResult:
    """The outcome of one race: who survived, when the others were dropped, what it cost."""

    name: str
    candidates: list[PolicySpec]
    instances: list[Instance]
    costs: np.ndarray  # (instances run, candidates): completion time, inf = failed, nan = not run (dropped)
    dropped_at: dict[int, int] = field(default_factory=dict)  # candidate index -> instances run when dropped
    log: list[str] = field(default_factory=list)

    @property
    def survivors(self) -> list[int]:
        return [j for j in range(len(self.candidates)) if j not in self.dropped_at]

    @property
    def trials_run(self) -> int:
        return int(np.count_nonzero(~np.isnan(self.costs)))

    def ranking(self) -> list[int]:
        """Candidates by the paper's order over the instances each ran: success rate, then median completion."""
        def key(j: int) -> tuple[float, float]:
            ran = self.costs[:, j][~np.isnan(self.costs[:, j])]
            times = ran[np.isfinite(ran)]
            rate = len(times) / len(ran) if len(ran) else 0.0
            return -rate, float(np.median(times)) if len(times) else math.inf
        return sorted(self.survivors, key=key) + sorted(self.dropped_at, key=lambda j: (-self.dropped_at[j], key(j)))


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
    version = engine_version(engine)
    result = RaceResult(name, candidates, list(instances), np.full((0, len(candidates)), np.nan))
    for start in range(0, len(instances), block):
        chunk = instances[start:start + block]
        alive = result.survivors
        cells = {(i, j): _cell(candidates[j], setup, seed, time_limit, config_overrides or {})
                 for i, (setup, seed) in enumerate(chunk, start) for j in alive}
        run_sweep(list(cells.values()), store, workers=workers, backend=backend, progress=False, engine=engine)
        rows = store.trials_by_key(cell.key(version).text for cell in cells.values())
        costs = np.full((len(chunk), len(candidates)), np.nan)
        for (i, j), cell in cells.items():
            row = rows.get(cell.key(version).text)
            if row is None or row["status"] != "ok":
                raise RuntimeError(f"race {name}: trial {candidates[j].label} on {chunk[i - start][0].label} seed "
                                   f"{chunk[i - start][1]} failed ({row and row['error']}); fix it and rerun")
            costs[i - start, j] = float(row["completion_time"]) if row["success"] else math.inf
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
    for r in results:
        lines += [f"## {r.name}", "", f"{len(r.instances)} instances available, {len(r.costs)} run; "
                  f"{len(r.survivors)} of {len(r.candidates)} candidates survive.", "",
                  "| rank | candidate | status | trials | success [95 % CI] | median completion (s) |",
                  "|---|---|---|---|---|---|"]
        for rank, j in enumerate(r.ranking(), start=1):
            ran = r.costs[:, j][~np.isnan(r.costs[:, j])]
            times = ran[np.isfinite(ran)]
            status = "alive" if j not in r.dropped_at else f"dropped after {r.dropped_at[j]}"
            rate = rate_text(len(times), len(ran))
            median = format_seconds(float(np.median(times))) if len(times) else "—"
            mark = "**" if rank <= top and j not in r.dropped_at else ""
            label = f"{mark}{candidate_label(r.candidates[j])}{mark}"
            lines.append(f"| {rank} | {label} | {status} | {len(ran)} | {rate} | {median} |")
        lines += ["", "Progress: " + "; ".join(r.log), ""]
    return "\n".join(lines) + "\n"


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
