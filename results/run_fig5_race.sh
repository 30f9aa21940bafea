#!/usr/bin/env bash
# Issue 11, step 6: race the 121 pairs of Fig. 5 in each of the 18 setups (F-Race per setup), on the compiled engine,
# on validation seeds 1000-1099 (never used for calibration); cheap setups first. Resumable: rerun the same command.
# Then confirm the top 3 of each setup on seeds 2000-2099 (not yet run).
# The stored trials were made by commit 937fe29 (code digest 45b90efad2ff). A later commit changed the numpy
# reference (not the kernels the engine runs), so its digest differs and the DB refuses it: resume from a snapshot
# of that commit (git worktree add --detach ../exp 937fe29; run this script there with the DB copied in), or start
# a new DB with the current code. Session 4 resumed it that way (setups 15x1.2 onwards, --workers 1): (15, 1.2)
# finished, (20, 1.2) begun; the per-setup races are independent, so the setup order may change between runs.
set -euo pipefail
cd "$(dirname "$0")/.."
.venv/bin/python -m evaluation race --pairs paper --seeds 1000-1099 --block 5 --first-test 10 --engine compiled \
    --setups 5x0.6 10x0.6 15x0.6 20x0.6 5x1.2 10x1.2 15x1.2 20x1.2 5x1.8 10x1.8 15x1.8 20x1.8 10x2.4 15x2.4 20x2.4 \
    10x3.0 15x3.0 20x3.0 --db results/fig5_race/race.db --out results/fig5_race --workers 2
