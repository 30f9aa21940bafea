#!/usr/bin/env bash
# Evaluation of results/run_d18_experiments.sh's two models: 10 held-out 10,000 s trials each on (10, 1.8), seeds
# 0-9 (the seeds of the main comparison), each model pinned by its digest.
set -euo pipefail
cd "$(dirname "$0")/.."
export OMP_NUM_THREADS=1
specs=()
for model in models/experiments/ppo_behaviours_10x1.8_via1.5_2000s.zip models/experiments/ppo_behaviours_10x1.8_3000s.zip
do
    specs+=("policies.learned.from_file:path=$model,digest=sha256-$(sha256sum "$model" | cut -c1-12)")
done
.venv/bin/python -m evaluation compare --policies "${specs[@]}" --setups 10x1.8 --seeds 0-9 --time-limit 10000 \
    --out results/learning/d18_experiments --workers 2 --no-progress
