#!/usr/bin/env bash
# Issue 11, step 7: Fig. 6 at full size: the six parameter sets (evaluation.setups.FIG6_SETS), N = 10, no prey,
# 100 trials (seeds 0-99) of 10,000 s each, sampled at nine instants, on the compiled engine (validated against
# pymunk for Fig. 6 curves in docs/engine-validation.md). Validation, never tuned on. Resumable: rerun it.
# The stored trials were made by commit 1fb8d25 (code digest 6e58807d3530); later code has another digest, so
# resume from a worktree of that commit or start a new DB.
set -euo pipefail
cd "$(dirname "$0")/.."
.venv/bin/python -m evaluation sweep --preset fig6 --engine compiled --db results/fig6_full/fig6.db --workers 1 \
    --no-progress
.venv/bin/python -m evaluation report results/fig6_full/fig6.db --out results/fig6_full/report
