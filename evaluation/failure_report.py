"""`python -m evaluation failures`: rerun trials with a `BreakRecorder` and report why their paths broke.

Each trial's record is one JSON line in `OUT/failures.jsonl`, keyed like a stored trial (policy, setup, seed, time
limit, code version); a rerun skips the keys already there, so an interrupted run resumes. `OUT/failures.md` gives,
per setup, the share of breaks in each class and the chain statistics of the trials with no path.
"""

from __future__ import annotations

import dataclasses
import json
import multiprocessing
import os
from collections import Counter, defaultdict
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np

from evaluation.failures import BREAK_CLASSES, FINISHED_BEHAVIOUR, BreakRecorder
from evaluation.measures import TOLERATED_BREAK as RESTORED_WITHIN
from evaluation.policies import PolicySpec, resolve_spec
from evaluation.setups import Setup
from evaluation.trial import code_version, run_trial
from policies.atomic import write_text_atomic


def trace_trial(policy: PolicySpec, setup: Setup, seed: int, time_limit: float) -> dict:
    """One trial with the recorder attached; its outcome and every break, as a JSON-ready dict."""
    recorder = BreakRecorder()
    result = run_trial(policy, setup, seed, time_limit=time_limit, observer=recorder)
    failures = recorder.result
    return {"key": _key(policy, setup, seed, time_limit), "setup": setup.label, "seed": seed,
            "success": result.success, "completion_time": result.completion_time,
            "first_path_time": result.first_path_time, "steps": result.steps,
            "tolerant_success": result.tolerant_success,
            "tolerant_completion_time": result.tolerant_completion_time,
            "path_steps": failures.path_steps, "max_reach": failures.max_reach,
            "max_chain_robots": failures.max_chain_robots, "mean_chains": failures.mean_chains,
            "multi_chain_share": failures.multi_chain_share,
            "breaks": [dataclasses.asdict(b) | {"restored_after": _finite_or_none(b.restored_after)}
                       for b in failures.breaks]}


def _finite_or_none(x: float) -> float | None:
    return x if np.isfinite(x) else None


def _key(policy: PolicySpec, setup: Setup, seed: int, time_limit: float) -> str:
    return json.dumps([policy.name, policy.params_json, setup.label, seed, time_limit, code_version()])


def run_failures(policy: PolicySpec, setups: list[Setup], seeds: list[int], time_limit: float, out: str | Path,
                 workers: int | None = None) -> list[Path]:
    """Trace every (setup, seed) not yet in OUT/failures.jsonl, appending each as it finishes; write the summary."""
    policy = resolve_spec(policy)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    lines = out / "failures.jsonl"
    done = {r["key"] for r in read_records(lines)}
    todo = [(s, seed) for s in setups for seed in seeds if _key(policy, s, seed, time_limit) not in done]
    workers = workers or os.cpu_count() or 1
    if todo:
        if lines.exists() and lines.stat().st_size and not lines.read_bytes().endswith(b"\n"):
            with lines.open("a") as sink:  # a line cut short by a kill: end it, so the next record starts afresh
                sink.write("\n")
        context = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(min(workers, len(todo)), mp_context=context) as pool, lines.open("a") as sink:
            futures = [pool.submit(trace_trial, policy, s, seed, time_limit) for s, seed in todo]
            for future in as_completed(futures):
                sink.write(json.dumps(future.result()) + "\n")
                sink.flush()
    wanted = {_key(policy, s, seed, time_limit) for s in setups for seed in seeds}
    records = [r for r in read_records(lines) if r["key"] in wanted]
    return [lines, write_text_atomic(out / "failures.md", summarise(records, policy, time_limit))]


def read_records(path: Path) -> list[dict]:
    """The JSON lines of a failures file; a last line cut short by a kill is ignored."""
    if not path.exists():
        return []
    records = []
    for line in path.read_text().splitlines():
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return records


def _share(k: int, n: int) -> str:
    return f"{100 * k / n:.0f} %" if n else "—"


def summarise(records: list[dict], policy: PolicySpec, time_limit: float) -> str:
    """Markdown: per setup, the break classes' shares and the chain statistics of the trials without a path."""
    by_setup: dict[str, list[dict]] = defaultdict(list)
    for r in records:
        by_setup[r["setup"]].append(r)
    lines = [f"# Why paths break: {policy.label}, {time_limit:,.0f} s trials, code {code_version()}", "",
             "Each break of a path before success, in the first class that fits (`evaluation/failures.py`). "
             f"'flicker' = a path was back within {RESTORED_WITHIN:g} s; 'crowd' = one or more robots not on the "
             "path were within 0.45 m of the prey.", "",
             "| setup | trials | success | breaks | " + " | ".join(BREAK_CLASSES)
             + " | flicker | crowd | path ends at a finished robot | median held (s) |",
             "|---" * (8 + len(BREAK_CLASSES)) + "|"]
    for setup, rs in sorted(by_setup.items()):
        breaks = [b for r in rs for b in r["breaks"]]
        counts = Counter(b["cause"] for b in breaks)
        n = len(breaks)
        flicker = sum(b["restored_after"] is not None and b["restored_after"] <= RESTORED_WITHIN for b in breaks)
        crowd = sum(b["crowd"] > 0 for b in breaks)
        held = f"{np.median([b['held'] for b in breaks]):.1f}" if breaks else "—"
        reported = [b for b in breaks if b.get("tail_behaviour", -1) >= 0]
        finished = (f"{100 * sum(b['tail_behaviour'] == FINISHED_BEHAVIOUR for b in reported) / len(reported):.0f} %"
                    if reported else "—")
        lines.append(f"| {setup} | {len(rs)} | {sum(r['success'] for r in rs)} | {n} | "
                     + " | ".join(_share(counts[c], n) for c in BREAK_CLASSES)
                     + f" | {_share(flicker, n)} | {_share(crowd, n)} | {finished} | {held} |")
    lines += ["", "## Chains in every trial", "",
              "| setup | trials with no path ever | longest chain reach, max over the trial: median / max (m) | "
              "its robots: median / max | nest-rooted chains, mean over steps | share of steps with >= 2 chains |",
              "|---|---|---|---|---|---|"]
    for setup, rs in sorted(by_setup.items()):
        never = sum(r["first_path_time"] is None for r in rs)
        reach = [r["max_reach"] for r in rs]
        robots = [r["max_chain_robots"] for r in rs]
        lines.append(f"| {setup} | {never} of {len(rs)} | {np.median(reach):.2f} / {max(reach):.2f} | "
                     f"{np.median(robots):.0f} / {max(robots)} | {np.mean([r['mean_chains'] for r in rs]):.2f} | "
                     f"{100 * np.mean([r['multi_chain_share'] for r in rs]):.0f} % |")
    return "\n".join(lines) + "\n"
