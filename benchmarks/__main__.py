"""Run the benchmark sections and print their tables: `python -m benchmarks [section ...]`."""

from __future__ import annotations

import platform
import sys
import time

SECTIONS = ("throughput", "peers", "parts", "ablation", "trials", "memory", "training", "engine")


def main(argv: list[str]) -> None:
    chosen = argv or list(SECTIONS)
    unknown = [s for s in chosen if s not in SECTIONS]
    if unknown:
        sys.exit(f"unknown section(s) {unknown}; choose from {SECTIONS}")
    import importlib

    import numba
    import numpy
    import pymunk

    print(f"# chainenv benchmarks ({time.strftime('%Y-%m-%d %H:%M')}, Python {platform.python_version()}, "
          f"numpy {numpy.__version__}, pymunk {pymunk.version}, numba {numba.__version__}, "
          f"{platform.processor() or platform.machine()})\n")
    for name in chosen:
        t0 = time.perf_counter()
        print(importlib.import_module(f"benchmarks.{name}").run())
        print(f"({name}: {time.perf_counter() - t0:.0f} s)\n", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
