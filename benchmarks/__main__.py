"""Run the benchmark sections and print their tables: `python -m benchmarks [section ...]`."""

from __future__ import annotations

import argparse
import importlib
import platform
import sys
import time

SECTIONS = ("throughput", "peers", "parts", "ablation", "trials", "memory", "training", "engine", "learned")


def parse_args(argv: list[str]) -> list[str]:
    """The sections to run, in order (all by default); an unknown one is a usage error."""
    parser = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__.split(":")[0] + "; "
                                     "docs/performance.md says what each measures and shows the figures.")
    parser.add_argument("sections", nargs="*", metavar="section", help=f"any of {', '.join(SECTIONS)} (default: all)")
    chosen = parser.parse_args(argv).sections or list(SECTIONS)
    unknown = [s for s in chosen if s not in SECTIONS]
    if unknown:
        parser.error(f"unknown section(s) {', '.join(unknown)}; choose from {', '.join(SECTIONS)}")
    return chosen


def main(argv: list[str]) -> None:
    chosen = parse_args(argv)
    import numba
    import numpy
    import pymunk

    print(f"# chainenv benchmarks ({time.strftime('%Y-%m-%d %H:%M')}, Python {platform.python_version()}, "
          f"numpy {numpy.__version__}, pymunk {pymunk.version}, numba {numba.__version__}, "
          f"{platform.processor() or platform.machine()})\n", flush=True)
    for name in chosen:
        print(f"## {name} ...", flush=True)  # a section can take minutes: say which one runs
        t0 = time.perf_counter()
        print(importlib.import_module(f"benchmarks.{name}").run())
        print(f"({name}: {time.perf_counter() - t0:.0f} s)\n", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
