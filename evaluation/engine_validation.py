"""The compiled engine validated against the env engine (pymunk), written as a Markdown report.

    python -m evaluation.engine_validation --db-dir results/engine_validation --out docs/engine-validation.md

1. Contact-free motion: the same trajectories as pymunk to 1e-9 m over 1,000 control steps.
2. Crowds of 20-100 robots steered at a corner or the nest: overlap no deeper than pymunk's, nobody leaves the arena.
3. Outcomes of paired trials (the same setups, seeds and parameters on both engines): success rates within each
   other's 95 % Wilson intervals; completion times pass a two-sample KS test (permutation p-value) at 5 %.
4. Fig. 6: the exploration curves of two parameter sets agree within their spread (|difference of the means| at
   most the larger of the two standard deviations at every instant).
The trials go through sweeps into one DB per engine (`env.db`, `compiled.db` in --db-dir), so a rerun resumes.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

from chainenv.batch import SOLVER_ITERATIONS
from evaluation.engine import ENGINES
from evaluation.engine_physics import crowd, free_motion
from evaluation.presets import reference
from evaluation.setups import FIG6_SETS, Setup, best_pair_stand_in, fig6_instants
from evaluation.stats import group_trials, ks_permutation_test, wilson_interval
from evaluation.store import Store
from evaluation.sweep import Cell, make_cells, run_sweep

SETUPS = (Setup(5, 0.6), Setup(5, 1.8), Setup(10, 1.8), Setup(20, 0.6), Setup(20, 1.8))
FIG6_PAIRS = (FIG6_SETS[0], FIG6_SETS[3])
FIG6_SETUP = Setup(10, None)
CROWDS = ((20, (2.5, 2.5)), (20, (0.0, 0.0)), (50, (2.5, -2.5)), (50, (0.0, 0.0)), (100, (-2.5, 2.5)),
          (100, (0.0, 0.0)))
CROWD_STEPS = 1000
ALPHA = 0.05


def outcome_cells(trials: int, time_limit: float) -> list[Cell]:
    """Each setup with its paper-best pair (`best_pair_stand_in`), seeds 0 .. trials-1."""
    return [cell for setup in SETUPS
            for cell in make_cells([reference(best_pair_stand_in(setup))], [setup], range(trials), time_limit)]


def fig6_cells(trials: int, time_limit: float) -> list[Cell]:
    return make_cells([reference(s.pair) for s in FIG6_PAIRS], [FIG6_SETUP], range(trials), time_limit,
                      sample_times=fig6_instants(time_limit))


def run_trials(db_dir: Path, cells: list[Cell], workers: int) -> dict[str, float]:
    """Both engines' sweeps (resuming); returns the core seconds each engine's stored trials took."""
    db_dir.mkdir(parents=True, exist_ok=True)
    cost = {}
    for engine in ENGINES:
        with Store(db_dir / f"{engine}.db") as store:
            run_sweep(cells, store, workers=workers, progress=False, engine=engine)
            cost[engine] = sum(r["wall_time"] or 0.0 for r in store.trials())
    return cost


def _rows(db: Path) -> tuple[list[dict], dict[str, list[dict]]]:
    with Store(db) as store:
        trials = [r for r in store.trials() if r["status"] == "ok"]
        samples: dict[str, list[dict]] = defaultdict(list)
        for s in store.samples():
            samples[s["key"]].append(s)
    return trials, samples


def physics_section() -> tuple[list[str], bool]:
    free = [free_motion(9, 1000, seed) for seed in range(3)]
    worst = max(p for p, _ in free)
    lines = ["## 1. Contact-free motion", "",
             f"Nine robots on contact-free curves (wheel commands redrawn every 50 steps), 1,000 control steps, three "
             f"seeds: the largest position difference from pymunk is **{worst:.2e} m** (headings: "
             f"{max(h for _, h in free):.2e} rad). Target: < 1e-9 m.", ""]
    ok = worst < 1e-9
    lines += ["## 2. Crowds", "",
              f"Every robot steered at one point until the crowd jams, {CROWD_STEPS} control steps from a random "
              "start; deepest overlap of any robot with a robot, a wall or the nest, per step (metres). The "
              f"engine's solver runs {SOLVER_ITERATIONS} alternating Gauss-Seidel passes (pymunk: 10 one-way).", "",
              "| N | goal | pymunk max | engine max | pymunk p99 | engine p99 | pymunk mean | engine mean | "
              "inside (pymunk, engine) |", "|---|---|---|---|---|---|---|---|---|"]
    worst_pymunk = worst_engine = 0.0
    for seed, (n, goal) in enumerate(CROWDS):
        pm, en = crowd(n, goal, CROWD_STEPS, seed)
        worst_pymunk, worst_engine = max(worst_pymunk, pm.overlaps.max()), max(worst_engine, en.overlaps.max())
        ok &= en.inside
        lines.append(f"| {n} | {goal} | {pm.overlaps.max():.4f} | {en.overlaps.max():.4f} | "
                     f"{np.percentile(pm.overlaps, 99):.4f} | {np.percentile(en.overlaps, 99):.4f} | "
                     f"{pm.overlaps.mean():.4f} | {en.overlaps.mean():.4f} | {pm.inside}, {en.inside} |")
    ok &= worst_engine <= worst_pymunk
    lines += ["", f"Deepest overlap over all crowds: pymunk {worst_pymunk:.4f} m, engine {worst_engine:.4f} m.", ""]
    return lines, ok


def outcome_section(db_dir: Path, trials: int, time_limit: float) -> tuple[list[str], bool]:
    groups = {engine: {g.setup: g for g in group_trials(_rows(db_dir / f"{engine}.db")[0])
                       if g.setup in SETUPS and g.time_limit == time_limit} for engine in ENGINES}
    lines = ["## 3. Outcomes of paired trials", "",
             f"{trials} trials per setup and engine, seeds 0-{trials - 1}, time limit {time_limit:,.0f} s, each setup "
             "with its `paper-best` pair; both engines start every seed from the same layout. Success: rate "
             "[95 % Wilson interval]; agree = each engine's rate lies in the other's interval. Completion times of "
             f"the successful trials: two-sample KS statistic and permutation p-value; pass = p >= {ALPHA}.", "",
             "| setup | pair | env success | compiled success | agree | env median completion (s) | "
             "compiled median (s) | KS D | p | pass |", "|---|---|---|---|---|---|---|---|---|---|"]
    ok = True
    for setup in SETUPS:
        env, comp = groups["env"].get(setup), groups["compiled"].get(setup)
        if env is None or comp is None:
            lines.append(f"| {setup.label} | missing trials | | | | | | | | |")
            ok = False
            continue
        env_ci, comp_ci = wilson_interval(env.successes, env.n), wilson_interval(comp.successes, comp.n)
        agree = _within(comp.rate, env_ci) and _within(env.rate, comp_ci)
        d, p = ks_permutation_test(list(env.completion_times), list(comp.completion_times))
        passed = not p < ALPHA  # nan (too few successes to test) is reported, not counted as a failure
        ok &= agree and passed
        pair = best_pair_stand_in(setup)

        def rate(g, ci):
            return f"{g.successes}/{g.n} = {100 * g.rate:.0f} % [{100 * ci[0]:.0f}, {100 * ci[1]:.0f}]"

        def median(g):
            return f"{np.median(g.completion_times):,.0f}" if g.completion_times else "—"

        lines.append(f"| {setup.label} | ({pair[0]:g}, {pair[1]:.4g}) | {rate(env, env_ci)} | {rate(comp, comp_ci)} | "
                     f"{'yes' if agree else 'NO'} | {median(env)} | {median(comp)} | {d:.3f} | {p:.3f} | "
                     f"{'yes' if passed else 'NO'} |")
    lines += ["", _paired_note(db_dir, time_limit), ""]
    return lines, ok


def _within(rate: float, interval: tuple[float, float]) -> bool:
    """rate inside the interval, up to rounding (Wilson's bound at 0 of 75 comes out as 1e-17, not 0)."""
    return interval[0] - 1e-12 <= rate <= interval[1] + 1e-12


def _paired_note(db_dir: Path, time_limit: float) -> str:
    """How often the two engines give the same outcome on the same seed (they need not: the physics differ)."""
    outcome = {}
    for engine in ENGINES:
        outcome[engine] = {(r["n_robots"], r["prey_distance"], r["seed"]): r["success"]
                           for r in _rows(db_dir / f"{engine}.db")[0] if r["time_limit"] == time_limit
                           and r["prey_distance"] is not None}
    common = sorted(set(outcome["env"]) & set(outcome["compiled"]))
    same = sum(outcome["env"][k] == outcome["compiled"][k] for k in common)
    return (f"Same outcome (success or not) on the same seed in {same} of {len(common)} paired trials: the engines' "
            "contact models differ, so trajectories part after the first contact and agreement is in distribution, "
            "not trial by trial.")


def fig6_section(db_dir: Path, time_limit: float) -> tuple[list[str], bool]:
    instants = fig6_instants(time_limit)
    curves: dict[tuple[str, tuple[float, float]], dict[float, list[float]]] = defaultdict(lambda: defaultdict(list))
    for engine in ENGINES:
        trials, samples = _rows(db_dir / f"{engine}.db")
        for row in trials:
            if row["prey_distance"] is not None or row["time_limit"] != time_limit:
                continue
            params = json.loads(row["params"])
            pair = (params["p_explore_to_chain"], params["p_chain_to_explore"])
            for s in samples[row["key"]]:
                curves[(engine, pair)][s["time"]].append(s["exploration"])
    lines = ["## 4. Fig. 6: exploration curves", "",
             f"N = 10 without prey, time limit {time_limit:,.0f} s; share of the arena explored, mean ± sd over the "
             "trials at each instant; agree = |difference of the means| <= the larger sd at every instant.", ""]
    ok = True
    for s in FIG6_PAIRS:
        env, comp = curves[("env", s.pair)], curves[("compiled", s.pair)]
        n_env, n_comp = len(env.get(instants[-1], [])), len(comp.get(instants[-1], []))
        lines += [f"Pair ({s.p_explore_to_chain:g}, {s.p_chain_to_explore:.4g}), {s.note}: {n_env} env and {n_comp} "
                  "compiled trials.", "", "| time (s) | env | compiled | difference / larger sd |", "|---|---|---|---|"]
        agree = bool(n_env and n_comp)
        for t in instants:
            a, b = np.asarray(env.get(t, [np.nan])), np.asarray(comp.get(t, [np.nan]))
            spread = max(a.std(), b.std())
            ratio = abs(a.mean() - b.mean()) / spread if spread > 0 else (0.0 if a.mean() == b.mean() else math.inf)
            agree &= ratio <= 1.0
            lines.append(f"| {t:,.0f} | {a.mean():.3f} ± {a.std():.3f} | {b.mean():.3f} ± {b.std():.3f} | "
                         f"{ratio:.2f} |")
        ok &= agree
        lines += ["", f"Agree: {'yes' if agree else 'NO'}.", ""]
    return lines, ok


def write_report(out: Path, db_dir: Path, args: argparse.Namespace, cost: dict[str, float]) -> None:
    physics, physics_ok = physics_section()
    outcomes, outcomes_ok = outcome_section(db_dir, args.trials, args.time_limit)
    fig6, fig6_ok = fig6_section(db_dir, args.fig6_time_limit)
    verdict = {True: "pass", False: "FAIL"}
    lines = ["# The compiled engine against the env engine (pymunk)", "",
             "Made by `results/run_engine_validation.sh` (`python -m evaluation.engine_validation "
             f"--db-dir {db_dir} --trials {args.trials} --time-limit {args.time_limit:g} --fig6-trials "
             f"{args.fig6_trials} --fig6-time-limit {args.fig6_time_limit:g}`); the trials are in `{db_dir}/env.db` "
             f"and `{db_dir}/compiled.db`. Written {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}.", "",
             "| check | verdict |", "|---|---|",
             f"| contact-free motion to 1e-9 m; crowds: overlap no deeper than pymunk's, nobody leaves the arena | "
             f"{verdict[physics_ok]} |",
             f"| outcomes: success rates within each other's 95 % intervals, completion times KS p >= {ALPHA} | "
             f"{verdict[outcomes_ok]} |",
             f"| Fig. 6 exploration curves within their spread | {verdict[fig6_ok]} |", "",
             f"The stored trials' wall times add up to {cost.get('env', 0):,.0f} s (env) and "
             f"{cost.get('compiled', 0):,.0f} s (compiled) of one core each. They ran at different times on a shared "
             "machine, so their ratio is no speed measure: `python -m benchmarks engine` measures that side by side.",
             ""] + physics + outcomes + fig6
    temporary = out.with_suffix(".tmp")
    temporary.write_text("\n".join(lines) + "\n")
    os.replace(temporary, out)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m evaluation.engine_validation", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--db-dir", type=Path, required=True, help="folder of the two engines' results DBs")
    parser.add_argument("--out", type=Path, required=True, help="the Markdown report")
    parser.add_argument("--trials", type=int, default=60, help="trials per setup and engine")
    parser.add_argument("--time-limit", type=float, default=2000.0, help="simulated seconds per outcome trial")
    parser.add_argument("--fig6-trials", type=int, default=20, help="no-prey trials per Fig. 6 pair and engine")
    parser.add_argument("--fig6-time-limit", type=float, default=2000.0)
    parser.add_argument("--workers", type=int, default=1, help="worker processes of each sweep")
    args = parser.parse_args(argv)
    for name in ("trials", "fig6_trials", "workers"):
        if getattr(args, name) < 1:
            parser.error(f"argument --{name.replace('_', '-')}: must be >= 1, got {getattr(args, name)}")
    for name in ("time_limit", "fig6_time_limit"):
        if not 0 < getattr(args, name) < math.inf:
            parser.error(f"argument --{name.replace('_', '-')}: must be a positive number of seconds")
    cells = outcome_cells(args.trials, args.time_limit) + fig6_cells(args.fig6_trials, args.fig6_time_limit)
    cost = run_trials(args.db_dir, cells, args.workers)
    write_report(args.out, args.db_dir, args, cost)
    print(args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
