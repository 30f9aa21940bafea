#!/usr/bin/env bash
# Issue 11, step 2: the reference controller after "a homeward explorer moves back to the nest" (paper 4), same
# trials as results/run_failures_baseline.sh, compared paired. Resumable: rerun to continue.
set -euo pipefail
cd "$(dirname "$0")/.."
.venv/bin/python -m evaluation failures --setups 10x1.8 10x2.4 --seeds 0-39 --time-limit 10000 \
    --out results/failures/homeward --workers 2
.venv/bin/python -m evaluation paired results/failures/baseline/failures.jsonl \
    results/failures/homeward/failures.jsonl --out results/failures/paired_homeward.md
