#!/usr/bin/env bash
# Is the weak (15, 1.2) and (20, 1.2) result of the reduced paper-best the stand-in pair's fault? The same setups and
# seeds (0-9, 10,000 s) with the paper's named pair (2^-3, 2^-8) instead of the stand-in (2^-1, 2^-4). Resumable.
set -euo pipefail
cd "$(dirname "$0")/.."
.venv/bin/python -m evaluation sweep --policies "reference:p_explore_to_chain=0.125,p_chain_to_explore=0.00390625" \
    --setups 15x1.2 20x1.2 --seeds 0-9 --db results/paper_pair_d12.db --workers 2 --no-progress
