#!/usr/bin/env bash
# Issue 5, "does a short memory help?": the D = 0.6 behaviours run of results/run_training.sh again, identical but
# for a stack of the last 4 decisions' observations as the policy's input (--frame-stack 4). Not shipped; compared
# with the shipped ppo_behaviours_10x0.6 by its training curve and by 10 held-out 10,000 s trials (seeds 0-9).
set -euo pipefail
cd "$(dirname "$0")/.."
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
[[ -f runs/fs4_behaviours_10x0.6/model.zip ]] || .venv/bin/python -m training.train_ppo --robots 10 --reward shaped \
    --seed 0 --copies 8 --episode-time 600 --batch-size 1024 --n-epochs 5 --checkpoint-every 1000000 --no-progress \
    --action-level behaviours --decision-steps 8 --gamma 0.99 --ent-coef 0.01 --n-steps 128 --frame-stack 4 \
    --distance 0.6 --total-steps 1500000 --out runs/fs4_behaviours_10x0.6
mkdir -p models/experiments
cp runs/fs4_behaviours_10x0.6/model.zip models/experiments/ppo_behaviours_fs4_10x0.6.zip
.venv/bin/python -m evaluation compare \
    --policies "policies.learned.from_file:path=models/ppo_behaviours_10x0.6.zip" \
    "policies.learned.from_file:path=models/experiments/ppo_behaviours_fs4_10x0.6.zip" \
    --setups 10x0.6 --seeds 0-9 --time-limit 10000 \
    --out results/learning/frame_stack --workers 1 --no-progress
