#!/usr/bin/env bash
# Issue 11, step 2: the literal reading of Explore -> Chain (ii) (join the moment the prey is in view,
# prey_join_distance = 0) on the env (pymunk), (10, 1.8), seeds 0-39, paired with the calibrated controller's run of
# results/run_calibration_confirm.sh on the same seeds. Resumable (failures.jsonl).
set -euo pipefail
cd "$(dirname "$0")/.."
.venv/bin/python -m evaluation failures --policy reference:prey_join_distance=0.0 --setups 10x1.8 --seeds 0-39 \
    --time-limit 10000 --out results/failures/literal_join --workers 1
.venv/bin/python -m evaluation paired results/failures/calibrated/failures.jsonl \
    results/failures/literal_join/failures.jsonl --out results/failures/paired_literal_join.md
