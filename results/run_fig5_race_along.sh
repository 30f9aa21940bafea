#!/usr/bin/env bash
# Issue 11, step 6, with the controller whose explorer moves along the chain: race the 121 pairs of Fig. 5 in each
# of the 18 setups (F-Race per setup), compiled engine, validation seeds 1000-1099 (never used for calibration).
# The setups the paper's claims single out go first: (10, 1.8) and (10, 2.4), then the rest of D >= 1.8, then D <= 1.2.
# Resumable: rerun the same command with the same code. The stored trials were made by commit 0cc4d3e (code digest
# cb37a7fb5870; later commits refactored the kernels without changing a result, but change the digest): run from a
# worktree of it, e.g.
#   git worktree add --detach /tmp/race 0cc4d3e && cd /tmp/race && ROOT=/path/to/checkout WORKERS=2 bash \
#       $ROOT/results/run_fig5_race_along.sh
# Session 5 ran it with WORKERS=2 and stopped it during 15x1.8. Then confirm the top 3 of each finished setup on
# seeds 2000-2099: results/run_fig5_confirm_along.sh.
set -euo pipefail
ROOT=${ROOT:-$(cd "$(dirname "$0")/.." && pwd)}
PY=${PY:-$ROOT/.venv/bin/python}
PYTHONPATH=$PWD "$PY" -m evaluation race --pairs paper --seeds 1000-1099 --block 5 --first-test 10 --engine compiled \
    --setups 10x1.8 10x2.4 15x1.8 20x1.8 15x2.4 20x2.4 10x3.0 15x3.0 20x3.0 5x1.8 5x0.6 10x0.6 15x0.6 20x0.6 5x1.2 \
    10x1.2 15x1.2 20x1.2 --db "$ROOT/results/fig5_race_along/race.db" --out "$ROOT/results/fig5_race_along" \
    --workers "${WORKERS:-1}"
