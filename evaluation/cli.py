"""The command line: `python -m evaluation {sweep, report, compare, race, failures, paired, export}`.

Bad arguments name the argument."""

from __future__ import annotations

import argparse
import importlib
import json
import math
import sys
from contextlib import nullcontext
from dataclasses import replace
from pathlib import Path
from types import ModuleType
from typing import Any

from evaluation.engine import ENGINES
from evaluation.policies import PolicySpec, PolicyUnavailable
from evaluation.presets import PRESETS
from evaluation.setups import Setup, parse_setup
from evaluation.store import Store, StoreError
from evaluation.sweep import Backend, SweepError, check_distinct, make_cells, run_sweep
from policies.atomic import write_text_atomic
from policies.config_options import SHORT_USAGE, HelpFormatter, add_set_option, overrides_from


def policy_arg(text: str) -> PolicySpec:
    """'reference' or 'reference:p_explore_to_chain=0.5,p_chain_to_explore=0.0625' or 'pkg.mod.Factory:k=v'."""
    name, _, rest = text.partition(":")
    if not name:
        raise argparse.ArgumentTypeError(f"{text!r}: expected NAME or NAME:key=value,...")
    params: dict[str, Any] = {}
    for item in filter(None, rest.split(",")):
        key, eq, value = item.partition("=")
        if not eq or not key:
            raise argparse.ArgumentTypeError(f"{text!r}: parameter {item!r} is not key=value")
        params[key] = _number(value)
    return PolicySpec(name, params)


def _number(text: str) -> Any:
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def setup_arg(text: str) -> Setup:
    """'10x1.8' -> Setup(10, 1.8), refused here (not as failed rows later) unless the env accepts it."""
    import chainenv

    try:
        setup = parse_setup(text)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from error
    try:
        chainenv.make_config(n_robots=setup.n_robots, prey_distance=setup.prey_distance)
    except ValueError as error:
        raise argparse.ArgumentTypeError(f"setup {text!r}: {error}") from error
    return setup


MAX_SEED = 2**63  # a seed is stored as an SQLite INTEGER (signed 64-bit)


def seeds_arg(text: str) -> list[int]:
    """'0-19', '3', or '0-9,20-29' -> seeds."""
    seeds: list[int] = []
    try:
        for part in text.split(","):
            first, dash, last = part.partition("-")
            lo, hi = int(first), int(last if dash else first)
            if hi < lo or lo < 0 or hi >= MAX_SEED:
                raise ValueError
            seeds.extend(range(lo, hi + 1))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected seeds like 0-19 or 0,5,7 or 0-9,20-29 "
                                         f"(each in 0..{MAX_SEED - 1})") from None
    return seeds


def positive(kind: type) -> Any:
    def parse(text: str) -> Any:
        try:
            value = kind(text)
        except ValueError:
            value = None
        if value is None or not value > 0 or not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{text!r}: expected a positive finite {kind.__name__}")
        return value
    return parse


OWNED_FIELDS = {"n_robots": "--setups", "prey_distance": "--setups", "max_cycles": "--time-limit"}
"""Config fields the sweep and compare commands set through their own options (refused in --set)."""


def config_arg(text: str) -> dict[str, Any]:
    """A JSON object of config overrides, as a report lists them: '{}' or '{"max_speed": 0.25}'."""
    try:
        value = json.loads(text)
    except json.JSONDecodeError:
        value = None
    if not isinstance(value, dict):
        raise argparse.ArgumentTypeError(f"{text!r} is not a JSON object of config overrides, e.g. '{{}}' or "
                                         "'{\"max_speed\": 0.25}'")
    return value


def _runner_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--workers", type=positive(int), help="worker processes (default: one per core; 1 = in-process)")
    p.add_argument("--ray", nargs="?", const="local", metavar="ADDRESS",
                   help="run cells as Ray tasks: a local Ray, or the cluster at ADDRESS (e.g. auto, ray://host:10001)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_set_option(p, OWNED_FIELDS)
    p.set_defaults(subparser=p)
    p.add_argument("--engine", choices=ENGINES, default="env",
                   help="env: the PettingZoo env (pymunk), any policy; compiled: the batched compiled engine, "
                        "about 10x faster, for the reference policy and learned models "
                        "(policies.learned.from_file:path=...,digest=...) (its own trial keys; README, Evaluation)")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m evaluation", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    sweep = sub.add_parser("sweep", help="run a preset or a grid of cells into a results DB (resumes)",
                           formatter_class=HelpFormatter, usage=SHORT_USAGE)
    sweep.add_argument("--preset", choices=sorted(PRESETS), help="; ".join(f"{k}: {v.description}"
                                                                          for k, v in PRESETS.items()))
    sweep.add_argument("--policies", nargs="+", type=policy_arg, metavar="SPEC", help="instead of a preset")
    sweep.add_argument("--setups", nargs="+", type=setup_arg, metavar="NxD", help="e.g. 10x1.8 10xnone")
    sweep.add_argument("--seeds", type=seeds_arg, help="e.g. 0-19 (with --policies)")
    sweep.add_argument("--trials", type=positive(int), help="seeds 0..trials-1 (overrides the preset's)")
    sweep.add_argument("--time-limit", type=positive(float), help="simulated seconds (default: preset's, or 10000)")
    sweep.add_argument("--db", required=True, type=Path, help="SQLite results file (created if missing)")
    _runner_args(sweep)
    report = sub.add_parser("report", help="figures (PNG, SVG) and summary.md from a results DB")
    report.add_argument("db", type=Path)
    report.add_argument("--out", required=True, type=Path)
    report.add_argument("--policy", help="the policy to report (default: reference, else the most common)")
    report.add_argument("--config", type=config_arg, metavar="JSON",
                        help="the config overrides of the trials to report, when the DB holds several ('{}' = none)")
    report.add_argument("--race-db", type=Path, help="the race DB the pairs were confirmed from (`race "
                        "--confirm-seeds`): its pair counts per setup settle the section 5.2 rows")
    compare = sub.add_parser("compare", help="two or more policies on the same setups and seeds",
                             formatter_class=HelpFormatter, usage=SHORT_USAGE)
    compare.add_argument("--policies", nargs="+", type=policy_arg, required=True, metavar="SPEC")
    compare.add_argument("--setups", nargs="+", type=setup_arg, required=True, metavar="NxD")
    compare.add_argument("--seeds", type=seeds_arg, required=True)
    compare.add_argument("--time-limit", type=positive(float), default=10_000.0)
    compare.add_argument("--out", required=True, type=Path)
    compare.add_argument("--db", type=Path, help="results DB (default: OUT/compare.db)")
    _runner_args(compare)
    race = sub.add_parser("race", help="F-Race over candidate policies or pairs, per setup or joint (resumes)")
    race.add_argument("--policies", nargs="+", type=policy_arg, metavar="SPEC", help="the candidates")
    race.add_argument("--pairs", choices=["paper"], help="paper: the 121 (P(e->c), P(c->e)) pairs of Fig. 5, "
                      "as the reference controller (with --params added to each)")
    race.add_argument("--params", type=policy_arg, metavar="reference:key=value,...",
                      help="with --pairs: other parameters of every candidate (e.g. calibrated distances)")
    race.add_argument("--setups", nargs="+", type=setup_arg, required=True, metavar="NxD")
    race.add_argument("--seeds", type=seeds_arg, required=True, help="the instances of each setup, in race order")
    race.add_argument("--joint", action="store_true", help="one race over all setups' instances (seed by seed) "
                      "instead of one race per setup")
    race.add_argument("--block", type=positive(int), default=5, help="instances per block (default 5)")
    race.add_argument("--first-test", type=positive(int), default=10, help="instances before the first test")
    race.add_argument("--alpha", type=positive(float), default=0.05)
    race.add_argument("--time-limit", type=positive(float), default=10_000.0)
    race.add_argument("--db", required=True, type=Path, help="SQLite results file (created if missing)")
    race.add_argument("--out", required=True, type=Path, help="folder for race.md")
    race.add_argument("--confirm-seeds", type=seeds_arg, help="after each race, rerun its leaders on these fresh "
                      "seeds (Fig. 5's confirmation; none of them may be raced on)")
    race.add_argument("--confirm-top", type=positive(int), default=3, help="leaders to confirm (default 3)")
    race.add_argument("--confirm-db", type=Path, help="SQLite file for the confirmation trials (default: --db)")
    _runner_args(race)
    failures = sub.add_parser("failures", help="rerun trials and classify why their paths broke (resumes)")
    failures.add_argument("--policy", type=policy_arg, default=PolicySpec("reference"), metavar="SPEC")
    failures.add_argument("--setups", nargs="+", type=setup_arg, required=True, metavar="NxD")
    failures.add_argument("--seeds", type=seeds_arg, required=True)
    failures.add_argument("--time-limit", type=positive(float), default=10_000.0)
    failures.add_argument("--out", required=True, type=Path, help="folder: failures.jsonl (resumed) and failures.md")
    failures.add_argument("--workers", type=positive(int), help="worker processes (default: one per core)")
    paired = sub.add_parser("paired", help="paired before/after comparison of two runs (same seeds): `failures` "
                            "files or results DBs")
    paired.add_argument("before", type=Path, help="failures.jsonl or results DB (.db) of the run before the change")
    paired.add_argument("after", type=Path, help="failures.jsonl or results DB (.db) of the run after it")
    paired.add_argument("--out", type=Path, help="also write the Markdown table here")
    export = sub.add_parser("export", help="trials and samples to CSV or Parquet")
    export.add_argument("db", type=Path)
    export.add_argument("--csv", type=Path, metavar="PATH")
    export.add_argument("--parquet", type=Path, metavar="PATH")
    return parser


def _backend(args: argparse.Namespace) -> Backend | None:
    if args.ray is None:
        return None
    from evaluation.ray_runner import RayBackend

    return RayBackend(None if args.ray == "local" else args.ray, args.workers)


def _sweep(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    if args.preset and (args.policies or args.setups or args.seeds):
        parser.error("argument --preset: not allowed with --policies/--setups/--seeds")
    overrides = overrides_from(args.subparser, args, OWNED_FIELDS)
    if args.preset:
        cells = [replace(c, config_overrides=overrides) for c in PRESETS[args.preset].cells(args.trials,
                                                                                           args.time_limit)]
    else:
        missing = [name for name in ("policies", "setups") if not getattr(args, name)]
        if missing or not (args.seeds or args.trials):
            parser.error("argument --preset: give a preset, or --policies, --setups and --seeds (or --trials)")
        seeds = args.seeds or range(args.trials)
        cells = make_cells(args.policies, args.setups, seeds, args.time_limit or 10_000.0, config_overrides=overrides)
    with Store(args.db) as store:
        counts = run_sweep(cells, store, args.workers, _backend(args), progress=not args.no_progress,
                           engine=args.engine)
    print(f"{len(cells)} cells: {counts['skipped']} already stored, {counts['ok']} run "
          f"({counts['successes']} successes), {counts['failed']} failed -> {args.db}")


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        if args.command == "sweep":
            _sweep(parser, args)
        elif args.command == "report":
            write_report = _needs_matplotlib("report", "evaluation.report").write_report
            if args.race_db and not args.race_db.is_file():
                parser.error(f"argument --race-db: {args.race_db} is not a file")
            for path in write_report(args.db, args.out, args.policy, args.config, args.race_db):
                print(path)
        elif args.command == "compare":
            try:
                check_distinct(args.policies)
            except ValueError as error:
                parser.error(f"argument --policies: {error}")
            run_compare = _needs_matplotlib("compare", "evaluation.compare").run_compare
            overrides = overrides_from(args.subparser, args, OWNED_FIELDS)
            for path in run_compare(args.policies, args.setups, args.seeds, args.out, args.time_limit, args.db,
                                    args.workers, _backend(args), progress=not args.no_progress,
                                    config_overrides=overrides, engine=args.engine):
                print(path)
        elif args.command == "race":
            _race(parser, args)
        elif args.command == "failures":
            from evaluation.failure_report import run_failures

            for path in run_failures(args.policy, args.setups, args.seeds, args.time_limit, args.out, args.workers):
                print(path)
        elif args.command == "paired":
            _paired(parser, args)
        else:
            _export(parser, args)
    except (StoreError, PolicyUnavailable, SweepError, RuntimeError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    except OSError as error:  # an output that cannot be written: a read-only folder, a full disk
        where = f" {error.filename}" if error.filename else ""
        print(f"error: cannot write{where}: {error.strerror or error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted: every finished trial is stored; rerun the same command to resume", file=sys.stderr)
        return 130
    return 0


def _race(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    from evaluation.race import confirm, race, write_race
    from evaluation.setups import PARAMETER_GRID

    if bool(args.policies) == bool(args.pairs):
        parser.error("argument --policies/--pairs: give exactly one")
    if args.params and not args.pairs:
        parser.error("argument --params: only with --pairs")
    if args.alpha >= 1:
        parser.error(f"argument --alpha: {args.alpha} must lie in (0, 1)")
    if args.confirm_seeds and (reused := sorted(set(args.seeds).intersection(args.confirm_seeds))):
        parser.error(f"argument --confirm-seeds: seed {reused[0]} is also in --seeds; confirmation needs fresh seeds")
    if args.confirm_db and not args.confirm_seeds:
        parser.error("argument --confirm-db: only with --confirm-seeds")
    extra = dict(args.params.params) if args.params else {}
    candidates = args.policies or [PolicySpec("reference", {**extra, "p_explore_to_chain": pe,
                                                            "p_chain_to_explore": pc}) for pe, pc in PARAMETER_GRID]
    if args.joint:
        races = [("joint: " + " + ".join(s.label for s in args.setups),
                  [(s, seed) for seed in args.seeds for s in args.setups])]
    else:
        races = [(s.label, [(s, seed) for seed in args.seeds]) for s in args.setups]
    overrides = overrides_from(args.subparser, args, OWNED_FIELDS)
    results = []
    backend = _backend(args)
    confirm_db = Store(args.confirm_db) if args.confirm_db else None
    with Store(args.db) as store, confirm_db or nullcontext(store) as confirm_store:
        for name, instances in races:  # race.md is rewritten after each race, so a stopped run keeps its report
            results.append(race(name, candidates, instances, store, args.time_limit, args.block, args.first_test,
                                args.alpha, args.workers, backend, progress=not args.no_progress,
                                engine=args.engine, config_overrides=overrides))
            path = write_race(results, args.out, args.time_limit, args.alpha)
            if args.confirm_seeds:
                confirm(results[-1], args.confirm_seeds, confirm_store, args.time_limit, args.confirm_top,
                        args.workers, backend, args.engine, overrides)
                path = write_race(results, args.out, args.time_limit, args.alpha)
    print(path)


def _paired(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    from evaluation.paired import markdown

    for name in ("before", "after"):
        if not getattr(args, name).is_file():
            parser.error(f"argument {name}: {getattr(args, name)} is not a file")
    try:
        text = markdown(args.before, args.after)
    except ValueError as error:
        parser.error(str(error))
    if args.out:
        write_text_atomic(args.out, text)
    print(text, end="")


def _needs_matplotlib(command: str, module: str) -> ModuleType:
    """Import a module that draws with matplotlib, or say which extra provides it."""
    try:
        return importlib.import_module(module)
    except ImportError as error:
        if not (error.name or "").startswith("matplotlib"):
            raise
        raise RuntimeError(f"{command} draws figures with matplotlib, which is not installed: "
                           "pip install 'chainenv[eval]'") from None


def _export(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    from evaluation.export import export_csv, export_parquet

    if not (args.csv or args.parquet):
        parser.error("argument --csv/--parquet: give at least one")
    for option, path in (("--csv", args.csv), ("--parquet", args.parquet)):
        if path and not path.parent.is_dir():
            parser.error(f"argument {option}: folder {path.parent} does not exist")
    if not args.db.exists():
        parser.error(f"argument db: {args.db} does not exist")
    for path, export in ((args.csv, export_csv), (args.parquet, export_parquet)):
        if path:
            for written in export(args.db, path):
                print(written)
