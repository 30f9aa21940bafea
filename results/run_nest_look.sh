#!/usr/bin/env bash
# Issue 11, step 2: a reading of paper 4, "A robot that finds the nest tries to follow an existing chain. If there is
# no chain, it will, with probability P(e->c) per time step, start a new chain itself": an explorer that has just
# found the nest (from search, or homeward) passes round it for `nest_look_steps` control steps (80 = about one
# orbit at 0.30 m) before it may start a chain. Not adopted (docs/reproduction.md); kept as a patch
# (results/reading_nest_look.patch: the parameter, the numpy reference, the kernels, the engine's memory).
# Compiled engine, the calibration set: (10, 1.8) and (10, 2.4), seeds 0-99, paired with the calibrated controller
# (results/ablations/calibrated.db for (10, 1.8)). Run from the repository root: results/run_nest_look.sh
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
SWEEP="python -m evaluation sweep --seeds 0-99 --time-limit 10000 --engine compiled --workers 1 --no-progress"
BASE=1fb8d25  # the commit the patch applies to
w=$(mktemp -d); git -C "$ROOT" worktree add -q --detach "$w" $BASE; ln -s "$ROOT/.venv" "$w/.venv"
git -C "$w" apply "$ROOT/results/reading_nest_look.patch"
(cd "$w" && .venv/bin/$SWEEP --setups 10x1.8 --policies reference:nest_look_steps=80 \
    --db "$ROOT/results/ablations/nest_look.db")
(cd "$w" && .venv/bin/$SWEEP --setups 10x2.4 --policies reference reference:nest_look_steps=80 \
    --db "$ROOT/results/ablations/nest_look_d24.db")
git -C "$ROOT" worktree remove --force "$w"
