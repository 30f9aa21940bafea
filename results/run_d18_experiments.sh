#!/usr/bin/env bash
# Issue 5, after the comparison: two more tries at D = 1.8 for the behaviours level, both starting from the shipped
# D = 1.2 model, with longer training episodes (the controller's own median completion at (10, 1.8) is 2,500-3,400 s,
# beyond the 600 s episodes the shipped models trained on). Same options as results/run_training.sh otherwise.
#   A: an intermediate stage at D = 1.5 (1,500,000 agent-decisions), then D = 1.8 (1,500,000), 2,000 s episodes;
#   B: D = 1.8 directly (3,000,000), 3,000 s episodes.
# Usage: results/run_d18_experiments.sh A|B (run side by side, one per core). Models go to models/experiments/.
set -euo pipefail
cd "$(dirname "$0")/.."
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
common=(--robots 10 --reward shaped --seed 0 --copies 8 --batch-size 1024 --n-epochs 5 --checkpoint-every 1000000
        --no-progress --action-level behaviours --decision-steps 8 --gamma 0.99 --ent-coef 0.01 --n-steps 128)
start=3000000  # agent-decisions in models/ppo_behaviours_10x1.2.zip
mkdir -p models/experiments
if [[ $1 == A ]]; then
    .venv/bin/python -m training.train_ppo "${common[@]}" --episode-time 2000 --resume models/ppo_behaviours_10x1.2.zip \
        --distance 1.5 --total-steps $((start + 1500000)) --out runs/d18_A_stage15
    .venv/bin/python -m training.train_ppo "${common[@]}" --episode-time 2000 \
        --resume runs/d18_A_stage15/model.zip --distance 1.8 --total-steps $((start + 3000000)) --out runs/d18_A
    cp runs/d18_A/model.zip models/experiments/ppo_behaviours_10x1.8_via1.5_2000s.zip
else
    .venv/bin/python -m training.train_ppo "${common[@]}" --episode-time 3000 --resume models/ppo_behaviours_10x1.2.zip \
        --distance 1.8 --total-steps $((start + 3000000)) --out runs/d18_B
    cp runs/d18_B/model.zip models/experiments/ppo_behaviours_10x1.8_3000s.zip
fi
