#!/usr/bin/env bash
# Issue 11, step 6, with the controller that looks round the nest (session 6, nest_look_steps 160): race the 121
# pairs of Fig. 5 in each of the 18 setups (F-Race per setup), compiled engine, validation seeds 1000-1099 (never
# used for calibration). (10, 1.8) and (10, 2.4) go first (the paper's claims about its pair), then the cheap setups
# D <= 1.2, then the rest by cost. Resumable: rerun the same command with the same code. The stored trials are keyed
# by the digest of the code of the commit that made them (session 6: see results/fig5_race_look/README.md); run it
# from a worktree of that commit, e.g.
#   git worktree add --detach /tmp/race COMMIT && cd /tmp/race && ROOT=/path/to/checkout WORKERS=2 bash \
#       $ROOT/results/run_fig5_race_look.sh
# Each setup's top 3 are confirmed on seeds 2000-2099 as soon as its race ends (--confirm-seeds, from session 7; the
# setups confirmed before by results/run_fig5_confirm_look.sh are the same trials in confirm.db, reused), and the
# Fig. 5 and Fig. 7 report is drawn from confirm.db at the end. The worktree of 82543f1 needs the race command of
# 6a41690 or later for that; its files lie outside the digest: `git checkout 6a41690 -- evaluation/race.py
# evaluation/cli.py` in the worktree.
set -euo pipefail
ROOT=${ROOT:-$(cd "$(dirname "$0")/.." && pwd)}
PY=${PY:-$ROOT/.venv/bin/python}
PYTHONPATH=$PWD "$PY" -m evaluation race --pairs paper --seeds 1000-1099 --block 5 --first-test 10 --engine compiled \
    --setups 10x1.8 10x2.4 5x0.6 10x0.6 15x0.6 20x0.6 5x1.2 10x1.2 15x1.2 20x1.2 15x1.8 20x1.8 5x1.8 15x2.4 \
    20x2.4 10x3.0 15x3.0 20x3.0 --db "$ROOT/results/fig5_race_look/race.db" --out "$ROOT/results/fig5_race_look" \
    --confirm-seeds 2000-2099 --confirm-db "$ROOT/results/fig5_race_look/confirm.db" --workers "${WORKERS:-1}" \
    --no-progress
# the report reads the stored trials only, so it runs from the checkout, with its report code (--race-db: 6a41690+)
cd "$ROOT" && "$PY" -m evaluation report results/fig5_race_look/confirm.db --race-db results/fig5_race_look/race.db \
    --out results/fig5_race_look/confirm_report
