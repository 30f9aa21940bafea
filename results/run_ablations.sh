#!/usr/bin/env bash
# Issue 11, step 2: re-justify the three documented departures by removing each, on the compiled engine,
# (10, 1.8), seeds 0-99 (calibration seeds), 10,000 s, against the calibrated controller on the same seeds.
# Ablations 1 and 2 are kernel patches (results/ablation_*.patch), applied in a worktree each; ablation 3 is a
# parameter: Explore -> Chain (ii) read literally (join the moment the prey is in view) = prey_join_distance 0.
# Run from the repository root: results/run_ablations.sh
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
SWEEP="python -m evaluation sweep --setups 10x1.8 --seeds 0-99 --time-limit 10000 --engine compiled --workers 1 --no-progress"
mkdir -p "$ROOT/results/ablations"
(cd "$ROOT" && .venv/bin/$SWEEP --policies reference --db results/ablations/calibrated.db)
(cd "$ROOT" && .venv/bin/$SWEEP --policies reference:prey_join_distance=0.0 --db results/ablations/literal_join.db)
for a in finished_stays folded_stay; do
    w=$(mktemp -d); git -C "$ROOT" worktree add -q --detach "$w" HEAD; ln -s "$ROOT/.venv" "$w/.venv"
    git -C "$w" apply "$ROOT/results/ablation_$a.patch"
    (cd "$w" && .venv/bin/$SWEEP --policies reference --db "$ROOT/results/ablations/$a.db")
    git -C "$ROOT" worktree remove --force "$w"
done
