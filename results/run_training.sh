#!/usr/bin/env bash
# Issue 5's shipped models: shared-parameter PPO at both action levels for (N, D) = (10, 0.6), (10, 1.2), (10, 1.8).
# A curriculum chain: the D = 0.6 model is trained from scratch, the D = 1.2 model continues it on D = 1.2 (--resume),
# the D = 1.8 model continues that on D = 1.8; each stage adds the same number of steps.
# All runs: seed 0, 8 env copies (80 slots), shaped team reward, 600 s training episodes, one torch thread.
# behaviours: one decision per 8 control steps (~1 s), gamma 0.99 per decision, 1,500,000 agent-decisions a stage.
# wheels: gamma 0.999 per control step, 8,000,000 agent-steps a stage.
# Usage: results/run_training.sh behaviours|wheels (the two levels run side by side, one per core).
# Training logs and checkpoints go to runs/ (not committed); the final models are copied to models/.
set -euo pipefail
cd "$(dirname "$0")/.."
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
level=$1
common=(--robots 10 --reward shaped --seed 0 --copies 8 --episode-time 600 --batch-size 1024 --n-epochs 5
        --checkpoint-every 1000000 --no-progress --action-level "$level")
if [[ $level == behaviours ]]; then
    common+=(--decision-steps 8 --gamma 0.99 --ent-coef 0.01 --n-steps 128); stage=1500000
else
    common+=(--gamma 0.999 --n-steps 256); stage=8000000
fi
previous=()
total=0
for d in 0.6 1.2 1.8; do
    name="ppo_${level}_10x${d}"
    total=$((total + stage))
    if [[ ! -f models/$name.zip ]]; then
        .venv/bin/python -m training.train_ppo "${common[@]}" "${previous[@]}" --distance "$d" \
            --total-steps "$total" --out "runs/$name"
        cp "runs/$name/model.zip" "models/$name.zip"
    fi
    if [[ $level == behaviours && $d == 1.8 && ! -f models/${name}_longer.done ]]; then
        # added after the first comparison, where this 1.8 model succeeded in 0 of 10 trials: the same model
        # continued for 3,000,000 more agent-decisions on D = 1.8; the result replaces it in models/
        .venv/bin/python -m training.train_ppo "${common[@]}" --resume "runs/$name/model.zip" --distance "$d" \
            --total-steps $((total + 2 * stage)) --out "runs/${name}_longer"
        cp "runs/${name}_longer/model.zip" "models/$name.zip"
        echo "runs/${name}_longer: $((total + 2 * stage)) agent-decisions in all" > "models/${name}_longer.done"
    fi
    previous=(--resume "models/$name.zip")
done

