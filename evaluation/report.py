"""`evaluation report DB`: the paper's figures and a Markdown summary from whatever part of a sweep a DB holds."""

from __future__ import annotations

import json
from collections import Counter, defaultdict
from pathlib import Path
from typing import Any

from evaluation import figures
from evaluation.paper import fig6_rows, fig7_rows, format_rate, format_seconds, format_tolerant_rate, setup_rows
from evaluation.presets import FIG6_SETUP
from evaluation.setups import FIG6_SETS, PAPER_SETUPS, Setup, prob_label
from evaluation.stats import PAIR_KEYS, Group, best_groups, group_trials
from evaluation.store import Store, StoreError, config_json
from policies.atomic import write_text_atomic

Series = dict[tuple[float, float], dict[float, dict[str, list[float]]]]


def pick_policy(rows: list[dict]) -> str | None:
    """The policy a report is about when none is named: 'reference' if present, else the most common one."""
    names = Counter(r["policy"] for r in rows if r["status"] == "ok")
    if not names:
        return None
    return "reference" if "reference" in names else names.most_common(1)[0][0]


def fig6_series(store: Store, rows: list[dict]) -> Series:
    """pair -> instant -> {'exploration': [...], 'chain_reach': [...]} over the no-prey N = 10 trials."""
    trials = {r["key"]: r for r in rows if r["prey_distance"] is None and r["n_robots"] == FIG6_SETUP.n_robots}
    series: Series = defaultdict(lambda: defaultdict(lambda: defaultdict(list)))
    for sample in store.samples():
        trial = trials.get(sample["key"])
        params = json.loads(trial["params"]) if trial else {}
        if trial is None or not all(k in params for k in PAIR_KEYS):
            continue
        by_measure = series[(float(params[PAIR_KEYS[0]]), float(params[PAIR_KEYS[1]]))][sample["time"]]
        for measure in (figures.EXPLORATION, figures.REACH):
            by_measure[measure].append(sample[measure])
    return series


def write_report(db: str | Path, out: str | Path, policy: str | None = None,
                 config: dict[str, Any] | None = None, race_db: str | Path | None = None) -> list[Path]:
    """Write the figures (PNG + SVG) and summary.md into `out`; returns the files written.

    The DB is opened read-only. `policy` picks the trials (default: `pick_policy`); `config` their config overrides,
    needed only when the policy's trials were run under several ({} = the defaults). `race_db`: the race the DB's
    pairs were confirmed from (`evaluation race --confirm-seeds`), whose pair counts settle the section 5.2 rows.
    """
    out = Path(out)
    with Store(db, read_only=True) as store:
        all_rows = store.trials()
        policy = policy or pick_policy(all_rows)
        names = Counter(r["policy"] for r in all_rows)
        if policy is not None and policy not in names:
            stored = ", ".join(f"{name} ({count} trials)" for name, count in names.most_common()) or "none"
            raise StoreError(f"{db} holds no trials of policy {policy!r}; stored policies: {stored}")
        rows = _one_config(db, policy, [r for r in all_rows if r["policy"] == policy], config)
        versions = sorted({r["code_version"] for r in rows})
        if len(versions) > 1:
            raise StoreError(f"{db} holds trials of policy {policy!r} from code versions {', '.join(versions)}; "
                             "a report over several versions would count cells twice")
        series = fig6_series(store, rows)
    raced = raced_pairs(race_db, policy, versions[0] if versions else None) if race_db else None
    groups = group_trials(rows)
    notes = {s.pair: s.note for s in FIG6_SETS}
    out.mkdir(parents=True, exist_ok=True)
    made = {"Fig. 5 (best pairs)": figures.fig5_best_pairs(groups, out),
            "Success heatmaps": figures.success_heatmaps(groups, out),
            "Fig. 6 (exploration, longest chain)": figures.fig6_exploration(series, out, notes),
            "Fig. 7 (completion time)": figures.fig7_completion(groups, out)}
    summary = write_text_atomic(out / "summary.md", _markdown(db, policy, all_rows, rows, groups, series, made,
                                                              raced))
    return [p for paths in made.values() for p in paths] + [summary]


def raced_pairs(race_db: str | Path, policy: str | None, version: str | None) -> dict[Setup, int]:
    """Per setup, the number of (P(e->c), P(c->e)) pairs with trials of `policy` in a race DB; refuses a race run by
    another code version than the confirmation's, whose leaders would not be this code's."""
    with Store(race_db, read_only=True) as store:
        rows = [r for r in store.trials() if r["policy"] == policy and r["status"] == "ok"]
    versions = sorted({r["code_version"] for r in rows})
    if version is not None and versions != [version]:
        raise StoreError(f"race DB {race_db} holds trials of policy {policy!r} from code versions "
                         f"{', '.join(versions) or 'none'}, not the report's {version}")
    return dict(Counter(g.setup for g in group_trials(rows) if g.pair))


def _one_config(db: str | Path, policy: str | None, rows: list[dict], config: dict[str, Any] | None) -> list[dict]:
    """The rows of one config: the one stored, or `config`; several stored and none chosen is an error."""
    stored = Counter(r["config"] for r in rows)
    listing = "; ".join(f"{text} ({count} trials)" for text, count in stored.most_common())
    if config is None:
        if len(stored) > 1:
            raise StoreError(f"{db} holds trials of policy {policy!r} under several config overrides: {listing}; "
                             "choose one with --config JSON")
        return rows
    chosen = [r for r in rows if r["config"] == config_json(config)]
    if not chosen:
        raise StoreError(f"{db} holds no trials of policy {policy!r} with config overrides {config_json(config)}; "
                         f"stored: {listing or 'none'}")
    return chosen


def _markdown(db: str | Path, policy: str | None, all_rows: list[dict], rows: list[dict], groups: list[Group],
              series: Series, made: dict[str, list[Path]], raced: dict[Setup, int] | None) -> str:
    failed = sum(r["status"] == "failed" for r in all_rows)
    configs = sorted({r["config"] for r in rows})
    lines = [f"# Evaluation report: `{Path(db).name}`", "",
             f"Policy: **{policy or 'none'}**, config overrides {', '.join(configs) or '{}'} ({{}} = the model of "
             f"docs/model.md). {len(rows)} of its trials stored ({len(all_rows)} in the DB, "
             f"{failed} failed cells, left out of every number). Success rates with 95 % Wilson intervals; "
             "completion times over successful trials, in simulated seconds.", ""]
    if raced is not None:
        counts = ", ".join(f"{raced[s]} in {s.label}" for s in PAPER_SETUPS if s in raced)
        lines += [f"The pairs are a race's leaders, confirmed on fresh seeds; the race compared {counts or 'no'} "
                  "pairs, which the section 5.2 rows count.", ""]
    lines += ["## Figures", ""]
    for title, paths in made.items():
        pngs = [p for p in paths if p.suffix == ".png"]
        lines.append(f"- {title}: " + (f"![{title}]({pngs[0].name})" if pngs else "skipped: no data in this DB"))
    lines += ["", "## Best pairs per setup (Fig. 5 order: success rate, then median completion time)", "",
              "| setup (N x D) | rank | P(e→c) | P(c→e) | success | median completion (s) | trials | "
              "success, tolerant path test |", "|---|---|---|---|---|---|---|---|"]
    for setup in figures.prey_setups(groups):
        for rank, g in enumerate(best_groups(groups, setup), start=1):
            lines.append(f"| {setup.label} | {rank} | {prob_label(g.pair[0])} | {prob_label(g.pair[1])} | "
                         f"{format_rate(g)} | {format_seconds(g.median_completion)} | {g.n} | "
                         f"{format_tolerant_rate(g)} |")
    lines += ["", "## Paper (section 5.2) vs ours, setup by setup", "", "| setup | paper | ours | agreement |",
              "|---|---|---|---|"]
    lines += [f"| {' | '.join(row)} |" for row in setup_rows(groups, raced)]
    lines += ["", "## Paper vs ours, Fig. 6 and Fig. 7", "", "| paper | ours | agreement |", "|---|---|---|"]
    lines += [f"| {' | '.join(row)} |" for row in fig6_rows(series) + fig7_rows(groups)]
    missing = [s.label for s in PAPER_SETUPS if not any(g.setup == s for g in groups)]
    if missing:
        lines += ["", f"Setups with no data in this DB: {', '.join(missing)}."]
    return "\n".join(lines) + "\n"
