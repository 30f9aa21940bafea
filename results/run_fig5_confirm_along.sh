#!/usr/bin/env bash
# Issue 11, step 6: confirm the race's top 3 pairs (results/fig5_race_along/race.md) on 100 fresh seeds, 2000-2099,
# 10,000 s, compiled engine, for the setups whose race has finished: (10, 1.8), (10, 2.4) and (15, 1.8) in session 5.
# Made by commit 0cc4d3e, as the race (run from a worktree of it; see results/run_fig5_race_along.sh).
set -euo pipefail
ROOT=${ROOT:-$(cd "$(dirname "$0")/.." && pwd)}
PY=${PY:-$ROOT/.venv/bin/python}
R="reference:p_explore_to_chain"
S="--seeds 2000-2099 --time-limit 10000 --engine compiled --workers 1 --no-progress --db $ROOT/results/fig5_race_along/confirm.db"
PYTHONPATH=$PWD "$PY" -m evaluation sweep --setups 10x1.8 $S --policies $R=0.0625,p_chain_to_explore=0.015625 \
    $R=0.015625,p_chain_to_explore=0.0078125 $R=0.03125,p_chain_to_explore=0.0078125
PYTHONPATH=$PWD "$PY" -m evaluation sweep --setups 10x2.4 $S --policies $R=0.015625,p_chain_to_explore=0.00390625 \
    $R=0.03125,p_chain_to_explore=0.0078125 $R=0.0078125,p_chain_to_explore=0.00390625
PYTHONPATH=$PWD "$PY" -m evaluation sweep --setups 15x1.8 $S --policies $R=0.25,p_chain_to_explore=0.015625 \
    $R=0.25,p_chain_to_explore=0.0078125 $R=0.0625,p_chain_to_explore=0.0078125
PYTHONPATH=$PWD "$PY" -m evaluation report "$ROOT/results/fig5_race_along/confirm.db" --out "$ROOT/results/fig5_race_along/confirm_report"
