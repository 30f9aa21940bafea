#!/usr/bin/env bash
# Issue 11: the controller with the explorer moving along the chain, on what was never tuned on.
# 1. `validation`: the paper's pair (0.125, 2^-8) on all 18 setups of section 5.1, fresh seeds 1000-1049, 10,000 s,
#    compiled engine (commit 43ea6be).
# 2. `fig6`: Fig. 6 at full size (6 sets x 100 trials x 10,000 s, no prey), compiled engine, and its report (commit
#    8294e0f: the same controller; 43ea6be added only the tolerant path test, which no-prey trials do not use).
# Run from the root of a worktree of that commit (the trials are keyed by its code's digest), e.g.
#   git worktree add --detach /tmp/w 43ea6be && cd /tmp/w && ROOT=/path/to/checkout PYTHONPATH=$PWD \
#       bash $ROOT/results/run_explore_validation.sh validation
set -euo pipefail
ROOT=${ROOT:-$(cd "$(dirname "$0")/.." && pwd)}
PY=${PY:-$ROOT/.venv/bin/python}
OUT=${OUT:-$ROOT/results/explore_along}
SETUPS="5x0.6 5x1.2 5x1.8 10x0.6 10x1.2 10x1.8 10x2.4 10x3.0 15x0.6 15x1.2 15x1.8 15x2.4 15x3.0 20x0.6 20x1.2 20x1.8 20x2.4 20x3.0"
if [ "${1:-validation}" = validation ]; then
    "$PY" -m evaluation sweep --setups $SETUPS --seeds 1000-1049 --time-limit 10000 --engine compiled --workers 1 \
        --no-progress --policies reference --db "$OUT/validation.db"
    "$PY" -m evaluation report "$OUT/validation.db" --out "$OUT/validation_report"
else
    "$PY" -m evaluation sweep --preset fig6 --engine compiled --db "$OUT/fig6/fig6.db" --workers 1 --no-progress
    "$PY" -m evaluation report "$OUT/fig6/fig6.db" --out "$OUT/fig6/report"
fi
