#!/usr/bin/env bash
# A stated reduction of the `fig6` preset (docs/reproduction.md): the six parameter sets, N = 10, no prey,
# 5 trials (seeds 0-4) of 2,500 s instead of 100 of 10,000 s, sampled at nine instants. Resumable.
set -euo pipefail
cd "$(dirname "$0")/.."
.venv/bin/python -m evaluation sweep --preset fig6 --trials 5 --time-limit 2500 --db results/fig6_reduced.db \
    --workers 2 --no-progress
.venv/bin/python -m evaluation report results/fig6_reduced.db --out results/report_fig6_reduced
