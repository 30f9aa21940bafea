#!/usr/bin/env bash
# Issue 5's shipped models: shared-parameter PPO at both action levels for (N, D) = (10, 0.6), (10, 1.2), (10, 1.8).
# D = 1.2 and 1.8 train on a curriculum (equal step shares per stage, ending at the target D).
# Each run: 3,000,000 agent-steps, seed 0, 8 env copies (80 slots), shaped team reward, 600 s training episodes.
# Training logs and checkpoints go to runs/ (not committed); the final models are copied to models/.
set -euo pipefail
cd "$(dirname "$0")/.."
common=(--robots 10 --reward shaped --total-steps 3000000 --seed 0 --copies 8 --episode-time 600
        --n-steps 256 --batch-size 1024 --n-epochs 5 --gamma 0.995 --checkpoint-every 1000000 --no-progress)
declare -A curriculum=([0.6]="0.6" [1.2]="0.6 1.2" [1.8]="0.6 1.2 1.8")
for level in behaviours wheels; do
    extra=(); [[ $level == behaviours ]] && extra=(--ent-coef 0.01)
    for d in 0.6 1.2 1.8; do
        name="ppo_${level}_10x${d}"
        [[ -f models/$name.zip ]] && continue
        # shellcheck disable=SC2086
        .venv/bin/python -m training.train_ppo "${common[@]}" "${extra[@]}" --action-level "$level" \
            --distance ${curriculum[$d]} --out "runs/$name"
        cp "runs/$name/model.zip" "models/$name.zip"
    done
done
