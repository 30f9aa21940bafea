#!/usr/bin/env bash
# Issue 11, step 3: the calibrated controller (tail_prey_pull = 1.0) on the env (pymunk), (10, 1.8), seeds 0-39,
# paired against the same controller before calibration (results/failures/homeward_motion, the same trials).
set -euo pipefail
cd "$(dirname "$0")/.."
.venv/bin/python -m evaluation failures --setups 10x1.8 --seeds 0-39 --time-limit 10000 \
    --out results/failures/calibrated --workers 2
.venv/bin/python -m evaluation paired results/failures/homeward_motion/failures.jsonl \
    results/failures/calibrated/failures.jsonl --out results/failures/paired_calibrated.md
