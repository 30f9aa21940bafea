#!/usr/bin/env bash
# Issue 11, step 6: confirm the top 3 pairs of each finished setup of the race with the look round the nest
# (results/fig5_race_look/race.md) on 100 fresh seeds, 2000-2099, 10,000 s, compiled engine. Session 6: (10, 1.8), (10, 2.4) and the four
# setups with D = 0.6.
# Made by commit 82543f1, as the race (run from a worktree of it; see results/run_fig5_race_look.sh).
set -euo pipefail
ROOT=${ROOT:-$(cd "$(dirname "$0")/.." && pwd)}
PY=${PY:-$ROOT/.venv/bin/python}
R="reference:p_explore_to_chain"
S="--seeds 2000-2099 --time-limit 10000 --engine compiled --workers 1 --no-progress --db $ROOT/results/fig5_race_look/confirm.db"
PYTHONPATH=$PWD "$PY" -m evaluation sweep --setups 10x1.8 $S --policies $R=0.125,p_chain_to_explore=0.015625 \
    $R=1,p_chain_to_explore=0.015625 $R=0.03125,p_chain_to_explore=0.0078125
PYTHONPATH=$PWD "$PY" -m evaluation sweep --setups 10x2.4 $S --policies $R=0.0625,p_chain_to_explore=0.0078125 \
    $R=0.015625,p_chain_to_explore=0.00390625 $R=0.0078125,p_chain_to_explore=0.00390625
pair() { echo "$R=$1,p_chain_to_explore=$2"; }  # P(e->c) P(c->e)
E1=0.5; E4=0.0625; E8=0.00390625; E9=0.001953125; E10=0.0009765625
PYTHONPATH=$PWD "$PY" -m evaluation sweep --setups 5x0.6 $S --policies $(pair $E10 $E10) $(pair $E9 $E10) $(pair $E8 $E10)
PYTHONPATH=$PWD "$PY" -m evaluation sweep --setups 10x0.6 $S --policies $(pair $E9 $E10) $(pair $E10 $E10) $(pair $E8 $E10)
PYTHONPATH=$PWD "$PY" -m evaluation sweep --setups 15x0.6 $S --policies $(pair $E1 $E10) $(pair $E8 $E10) $(pair $E9 $E10)
PYTHONPATH=$PWD "$PY" -m evaluation sweep --setups 20x0.6 $S --policies $(pair $E9 $E4) $(pair $E10 $E4) $(pair $E4 $E9)
PYTHONPATH=$PWD "$PY" -m evaluation report "$ROOT/results/fig5_race_look/confirm.db" --out "$ROOT/results/fig5_race_look/confirm_report"
