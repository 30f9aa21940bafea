#!/usr/bin/env bash
# Issue 3's figures: the reference controller with (0.125, 0.004) on (N, D) = (10, 1.2) and (10, 1.8), seeds 0-19,
# 10,000 s each (policy seeds derived from the trial seeds by evaluation.run_trial). Resumable.
set -euo pipefail
cd "$(dirname "$0")/.."
.venv/bin/python -m evaluation sweep --policies "reference:p_explore_to_chain=0.125,p_chain_to_explore=0.004" \
    --setups 10x1.2 10x1.8 --seeds 0-19 --db results/controller_n10.db --workers 2 --no-progress
