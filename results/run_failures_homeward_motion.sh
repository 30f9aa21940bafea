#!/usr/bin/env bash
# Issue 11, step 2, second reading: a homeward explorer moves back to the nest (motion), while Fig. 4's prey
# transitions (Explore -> Finished, Explore -> Chain (ii)) hold for every explorer. Same trials as the baseline.
set -euo pipefail
cd "$(dirname "$0")/.."
.venv/bin/python -m evaluation failures --setups 10x1.8 --seeds 0-39 --time-limit 10000 \
    --out results/failures/homeward_motion --workers 2
.venv/bin/python -m evaluation paired results/failures/baseline/failures.jsonl \
    results/failures/homeward_motion/failures.jsonl --out results/failures/paired_homeward_motion.md
