"""`evaluation compare`: two or more policies on the same setups and seeds, one Markdown table and one plot.

Success rates carry 95 % Wilson intervals; median completion times (successful trials) 95 % bootstrap intervals.
The trials go through a sweep into a DB, so a rerun reuses what is stored.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from evaluation.figures import save  # noqa: E402
from evaluation.measures import TOLERATED_BREAK  # noqa: E402
from evaluation.policies import PolicySpec  # noqa: E402
from evaluation.setups import Setup  # noqa: E402
from evaluation.paired import PAIRED_FIELDS, compare_runs, comparison_cells  # noqa: E402
from evaluation.paper import rate_text  # noqa: E402
from evaluation.stats import bootstrap_median_interval, wilson_interval  # noqa: E402
from evaluation.store import Store, config_json  # noqa: E402
from evaluation.sweep import Backend, Cell, check_distinct, make_cells, run_sweep  # noqa: E402
from evaluation.engine import engine_version  # noqa: E402
from policies.atomic import write_text_atomic  # noqa: E402


def run_compare(policies: list[PolicySpec], setups: list[Setup], seeds: list[int], out: str | Path,
                time_limit: float, db: str | Path | None = None, workers: int | None = None,
                backend: Backend | None = None, progress: bool = True,
                config_overrides: dict[str, Any] | None = None, engine: str = "env") -> list[Path]:
    """Run every policy on every setup and seed (resuming from `db`), then write compare.md and compare.png/svg.

    `config_overrides` (chainenv config fields) apply to every trial and are part of each stored key. engine:
    'env' (the PettingZoo env, pymunk) or 'compiled' (the batched engine: the reference policy and learned models)."""
    check_distinct(policies)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    cells = make_cells(policies, setups, seeds, time_limit, config_overrides=config_overrides)
    version = engine_version(engine)
    with Store(db or out / "compare.db") as store:
        run_sweep(cells, store, workers=workers, backend=backend, progress=progress, engine=engine)
        by_key = store.trials_by_key(cell.key(version).text for cell in cells)
    table = _summarise(cells, by_key, version)
    paired = _paired(cells, by_key, version)
    markdown = write_text_atomic(out / "compare.md", _markdown(table, time_limit, config_overrides or {}) + paired)
    return _plot(table, out) + [markdown]


def _summarise(cells: list[Cell], by_key: dict[str, dict], version: str) -> dict[tuple[str, str], dict]:
    """(policy label, setup label) -> n, successes, failed cells, rate CI, median and its CI."""
    table: dict[tuple[str, str], dict] = {}
    for cell in cells:
        entry = table.setdefault((cell.policy.label, cell.setup.label), {"n": 0, "successes": 0, "failed": 0,
                                                                          "times": [], "tolerant": 0})
        row = by_key.get(cell.key(version).text)
        if row is None or row["status"] != "ok":
            entry["failed"] += 1
            continue
        entry["n"] += 1
        entry["tolerant"] += bool(row.get("tolerant_success"))
        if row["success"]:
            entry["successes"] += 1
            entry["times"].append(float(row["completion_time"]))
    for entry in table.values():
        entry["rate"] = entry["successes"] / entry["n"] if entry["n"] else math.nan
        entry["rate_ci"] = wilson_interval(entry["successes"], entry["n"])
        entry["median"] = float(np.median(entry["times"])) if entry["times"] else math.nan
        entry["median_ci"] = bootstrap_median_interval(entry["times"])
    return table


def _paired(cells: list[Cell], by_key: dict[str, dict], version: str) -> str:
    """Every policy against the first one given, setup by setup over the same seeds (`evaluation.paired`): success
    difference with its paired interval and exact McNemar p, and the completion-time ratio where both succeed."""
    records: dict[str, list[dict]] = {}
    for cell in cells:
        row = by_key.get(cell.key(version).text)
        if row is not None and row["status"] == "ok":
            records.setdefault(cell.policy.label, []).append(
                {"setup": cell.setup.label, "seed": cell.seed, **{k: row[k] for k in PAIRED_FIELDS}})
    baseline = cells[0].policy.label if cells else None
    others = [label for label in dict.fromkeys(c.policy.label for c in cells) if label != baseline]
    if baseline not in records or not others:
        return ""
    lines = ["", f"## Paired against {baseline}", "",
             "Seed by seed on the seeds both ran (strict path test): successes of the first policy and of the other, "
             "the difference with its 95 % paired-bootstrap interval and the exact McNemar p; where both succeed, "
             "the median per-seed completion-time ratio (other / first) and its sign-flip permutation p.", "",
             "| setup | policy | seeds | success, first | success, this | difference [95 % CI] | McNemar p | "
             "both succeed | completion this / first (median ratio) | permutation p |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for label in others:
        lines += [f"| {r['setup']} | {label} | {comparison_cells(r)}"
                  for r in compare_runs(records[baseline], records.get(label, []))]
    return "\n".join(lines) + "\n"


def _markdown(table: dict[tuple[str, str], dict], time_limit: float, config_overrides: dict[str, Any]) -> str:
    lines = [f"# Policy comparison (time limit {time_limit:,.0f} s)", "",
             f"Config overrides: {config_json(config_overrides)} ({{}} = the model of docs/model.md).", "",
             "Success rate with 95 % Wilson interval; median completion time of the successful trials with 95 % "
             "bootstrap interval (simulated seconds).", "",
             f"| setup (N x D) | policy | trials | success | median completion (s) | failed cells | success, tolerant "
             f"path test (breaks <= {TOLERATED_BREAK:g} s ignored) |", "|---|---|---|---|---|---|---|"]
    for (policy, setup), e in sorted(table.items(), key=lambda kv: (kv[0][1], kv[0][0])):
        rate = rate_text(e["successes"], e["n"])
        m_lo, m_hi = e["median_ci"]
        median = "—" if math.isnan(e["median"]) else f"{e['median']:,.0f} [{m_lo:,.0f}, {m_hi:,.0f}]"
        tolerant = rate_text(e["tolerant"], e["n"])
        lines.append(f"| {setup} | {policy} | {e['n']} | {rate} | {median} | {e['failed']} | {tolerant} |")
    return "\n".join(lines) + "\n"


def _plot(table: dict[tuple[str, str], dict], out: Path) -> list[Path]:
    policies = sorted({p for p, _ in table})
    setups = sorted({s for _, s in table})
    fig, (ax_rate, ax_time) = plt.subplots(1, 2, figsize=(max(9.0, 1.6 * len(setups) * 2), 4.4))
    width = 0.8 / len(policies)
    for i, policy in enumerate(policies):
        x = np.arange(len(setups)) - 0.4 + width * (i + 0.5)
        entries = [table.get((policy, s)) for s in setups]
        rate = np.array([100 * e["rate"] for e in entries])
        rate_err = np.array([[100 * (e["rate"] - e["rate_ci"][0]), 100 * (e["rate_ci"][1] - e["rate"])]
                             for e in entries]).T
        ax_rate.errorbar(x, rate, yerr=np.clip(np.nan_to_num(rate_err), 0, None), fmt="o", capsize=3, label=policy)
        median = np.array([e["median"] for e in entries])
        median_err = np.array([[e["median"] - e["median_ci"][0], e["median_ci"][1] - e["median"]]
                               for e in entries]).T
        ax_time.errorbar(x, median, yerr=np.clip(np.nan_to_num(median_err), 0, None), fmt="s", capsize=3, label=policy)
    for ax in (ax_rate, ax_time):
        ax.set_xticks(range(len(setups)), setups)
        ax.set_xlabel("setup N x D (robots x m)")
        ax.grid(axis="y", alpha=0.3)
    ax_rate.set_ylabel("success rate (%), 95 % Wilson CI")
    ax_rate.set_ylim(-5, 105)
    ax_time.set_ylabel("median completion time (s), 95 % bootstrap CI")
    ax_time.set_ylim(bottom=0)
    handles, labels = ax_rate.get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=min(3, len(labels)), fontsize=8, bbox_to_anchor=(0.5, -0.08))
    fig.suptitle("Policy comparison on the same setups and seeds")
    return save(fig, out, "compare")
