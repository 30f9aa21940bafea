#!/usr/bin/env bash
# Issue 11, step 6, with the controller whose explorer moves along the chain: race the 121 pairs of Fig. 5 in each
# of the 18 setups (F-Race per setup), compiled engine, validation seeds 1000-1099 (never used for calibration).
# The setups the paper's claims single out go first: (10, 1.8) and (10, 2.4), then the rest of D >= 1.8, then D <= 1.2.
# Resumable: rerun the same command with the same code. The trials are keyed by the code digest of commit RACE_COMMIT
# below: run from a worktree of it, e.g.
#   git worktree add --detach /tmp/race $RACE_COMMIT && cd /tmp/race && ROOT=/path/to/checkout bash \
#       $ROOT/results/run_fig5_race_along.sh
# Then confirm the top 3 of each setup on seeds 2000-2099.
set -euo pipefail
ROOT=${ROOT:-$(cd "$(dirname "$0")/.." && pwd)}
PY=${PY:-$ROOT/.venv/bin/python}
PYTHONPATH=$PWD "$PY" -m evaluation race --pairs paper --seeds 1000-1099 --block 5 --first-test 10 --engine compiled \
    --setups 10x1.8 10x2.4 15x1.8 20x1.8 15x2.4 20x2.4 10x3.0 15x3.0 20x3.0 5x1.8 5x0.6 10x0.6 15x0.6 20x0.6 5x1.2 \
    10x1.2 15x1.2 20x1.2 --db "$ROOT/results/fig5_race_along/race.db" --out "$ROOT/results/fig5_race_along" \
    --workers "${WORKERS:-1}"
