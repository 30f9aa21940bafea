#!/usr/bin/env bash
# Issue 13, second half: PPO fine-tuning of the clone of today's controller, with a decaying behaviour-cloning term
# towards it and a critic warm-up (docs/learning.md, Fine-tuning).
#   results/run_finetune.sh train 1.8     # fine-tune models/clone_along_behaviours_10x1.8.zip at (10, 1.8)
#   results/run_finetune.sh compare 1.8   # controller vs clone vs fine-tuned, sampled, seeds 0-49, compiled engine
#   results/run_finetune.sh checkpoint 1.8 8000000   # a checkpoint of the run, the same way, into the same DB
#   results/run_finetune.sh confirm 1.8   # that checkpoint, the controller and the clone on fresh seeds 50-99
#   results/run_finetune.sh best          # the controller with the race's best pairs on the same seeds
#   results/run_finetune.sh across        # the (10, 1.8) checkpoint at (10, 2.4)
#   results/run_finetune.sh curves        # the training curves of the runs made
#   results/run_finetune.sh generalist 1.8   # the same recipe from the generalist, to 8 M, and its comparison
#   results/run_finetune.sh clone-best 1.8   # the same from the best-pair clone of (10, 2.4) (also with 2.4)
# (and the same with 2.4). One process, one torch thread. Training envs use seeds 3000-3015 (no evaluation or
# cloning run uses them). Resumable: compare reuses the trials in the DB; an interrupted train saves its model
# (continue with the same options but --resume runs/finetune_10xD/model.zip --bc-model CLONE: the BC target stays
# the clone, and the schedule goes on from the model's step count).
set -euo pipefail
cd "$(dirname "$0")/.."
python=${PYTHON:-.venv/bin/python}
out=results/learning/finetune
clone=models/clone_along_behaviours_10x1.8.zip
distance=${2:-1.8}
run=runs/finetune_10x$distance
# a sampled learned model's spec, pinned to its file's digest
spec() { echo "policies.learned.from_file:path=$1,digest=sha256-$(sha256sum "$1" | cut -c1-12),deterministic=0"; }
# the fine-tuning recipe from model $1 into run folder $2, to $3 agent-decisions, at (10, $distance): the first
# 1,600,000 fit the critic only (the actor frozen), the BC weight then falls from 1 to 0 over 6,400,000; sparse team
# reward (10 at success, 0.01 per step with a path), gamma 0.999 per control step (a decision is one control step)
finetune() {
    "$python" -m training.train_ppo --resume "$1" --out "$2" --robots 10 --distance "$distance" \
        --action-level behaviours --previous-primitive --schema-params controller --explore along \
        --engine compiled --reward sparse --seed 3000 --copies 16 --episode-time 3000 \
        --n-steps 512 --batch-size 4096 --n-epochs 4 --learning-rate 1e-4 --gamma 0.999 --ent-coef 0 \
        --total-steps "$3" --critic-warmup-steps 1600000 --bc-coef 1 --bc-decay-steps 6400000 \
        --checkpoint-every 1000000 --no-progress
}
case "${1:-}" in
train)
    # 16,000,000 agent-decisions
    mkdir -p "$out"
    finetune "$clone" "$run" 16000000
    cp "$run/train_config.json" "$out/train_config_10x$distance.json"
    ;;
generalist)
    # session 7: the same recipe from the generalist (models/generalist_behaviours.zip, cloned across the 18 setups)
    # at (10, D), stopped at 8,000,000 agent-decisions, where the BC weight reaches 0 (the point that was best at
    # (10, 1.8) above); then it against the controller (the paper's pair) and the generalist at (10, 1.8) and
    # (10, 2.4), seeds 0-49, into the generalist's comparison DB
    generalist=models/generalist_behaviours.zip
    grun=runs/finetune_generalist_10x$distance
    finetune "$generalist" "$grun" 8000000
    model=models/experiments/finetune_generalist_10x$distance.zip
    cp "$grun/model.zip" "$model"
    cp "$grun/train_config.json" "$out/train_config_generalist_10x$distance.json"
    gout=results/learning/imitation/generalist
    "$python" -m evaluation compare --policies reference "$(spec "$generalist")" "$(spec "$model")" \
        --setups 10x1.8 10x2.4 --seeds 0-49 --time-limit 10000 --engine compiled --workers 1 --no-progress \
        --db "$gout/compare.db" --out "$gout/finetuned_10x$distance"
    ;;
compare)
    # the paper's pair (the reference controller's default), the clone and the fine-tuned model sampling their
    # primitives (deterministic=0), seeded by the trial's policy seed; 10,000 s trials, seeds 0-49
    model=models/finetune_behaviours_10x$distance.zip
    [[ -f "$model" ]] || cp "$run/model.zip" "$model"
    "$python" -m evaluation compare --policies reference "$(spec "$clone")" "$(spec "$model")" \
        --setups "10x$distance" --seeds 0-49 --time-limit 10000 --engine compiled --workers 1 --no-progress \
        --db "$out/compare.db" --out "$out/10x$distance"
    PYTHONPATH=${PYTHONPATH:-.} "$python" results/learning/finetune/paired.py "$out/compare.db" --out "$out/paired.md"
    ;;
checkpoint)
    # one checkpoint of the run (the steps as the third argument; 8000000: where the BC weight reached 0), sampled,
    # with the controller and the clone (their trials reused where the DB holds them)
    steps=${3:?usage: $0 checkpoint D STEPS}
    model=models/experiments/finetune_behaviours_10x${distance}_${steps}.zip
    mkdir -p models/experiments
    [[ -f "$model" ]] || cp "$run/checkpoints/ppo_${steps}_steps.zip" "$model"
    "$python" -m evaluation compare --policies reference "$(spec "$clone")" "$(spec "$model")" --setups "10x$distance" --seeds 0-49 --time-limit 10000 \
        --engine compiled --workers 1 --no-progress --db "$out/compare.db" --out "$out/10x${distance}_${steps}"
    PYTHONPATH=${PYTHONPATH:-.} "$python" results/learning/finetune/paired.py "$out/compare.db" --out "$out/paired.md"
    ;;
confirm)
    # the 8,000,000-step checkpoint against the controller and the clone on fresh seeds 50-99 (its own DB)
    model=models/experiments/finetune_behaviours_10x${distance}_8000000.zip
    "$python" -m evaluation compare --policies reference "$(spec "$clone")" "$(spec "$model")" \
        --setups "10x$distance" --seeds 50-99 --time-limit 10000 --engine compiled --workers 1 --no-progress \
        --db "$out/confirm/compare.db" --out "$out/confirm/10x$distance"
    PYTHONPATH=${PYTHONPATH:-.} "$python" results/learning/finetune/paired.py "$out/confirm/compare.db" \
        --out "$out/confirm/paired.md"
    ;;
best)
    # the controller with the race's best pair (docs/reproduction.md; confirmed on seeds 2000-2099) on the same
    # seeds: (2^-5, 2^-7) at (10, 1.8) on 0-49 and 50-99, (2^-7, 2^-8) at (10, 2.4) on 0-49
    best18="reference:p_explore_to_chain=0.03125,p_chain_to_explore=0.0078125"
    best24="reference:p_explore_to_chain=0.0078125,p_chain_to_explore=0.00390625"
    for run_args in "$best18 10x1.8 0-49 $out" "$best18 10x1.8 50-99 $out/confirm" "$best24 10x2.4 0-49 $out"; do
        read -r policy nxd seeds db_dir <<< "$run_args"
        "$python" -m evaluation compare --policies "$policy" --setups "$nxd" --seeds "$seeds" --time-limit 10000 \
            --engine compiled --workers 1 --no-progress --db "$db_dir/compare.db" --out "$db_dir/best_pair_$nxd"
        PYTHONPATH=${PYTHONPATH:-.} "$python" results/learning/finetune/paired.py "$db_dir/compare.db" \
            --out "$db_dir/paired.md"
    done
    ;;
across)
    # the model fine-tuned at (10, 1.8), its 8,000,000 checkpoint, at (10, 2.4) on seeds 0-49, into the same DB
    model=models/experiments/finetune_behaviours_10x1.8_8000000.zip
    "$python" -m evaluation compare --policies "$(spec "$model")" --setups 10x2.4 --seeds 0-49 --time-limit 10000 \
        --engine compiled --workers 1 --no-progress --db "$out/compare.db" --out "$out/across_10x2.4"
    PYTHONPATH=${PYTHONPATH:-.} "$python" results/learning/finetune/paired.py "$out/compare.db" --out "$out/paired.md"
    ;;
curves)
    "$python" -m training.curves runs/finetune_10x* --fine-tuning --out "$out/curves"
    ;;
clone-best)
    # session 8: the same recipe, to 8,000,000 agent-decisions (where the BC weight reaches 0), from the clone of the
    # controller with (10, 2.4)'s best pair (results/run_imitation.sh best-2.4), trained at (10, D); its curves;
    # then it at (10, 2.4), seeds 0-49, in that clone's comparison DB (results/learning/imitation/best_10x2.4)
    cbest=models/clone_best_behaviours_10x2.4.zip
    crun=runs/finetune_clone_best_at$distance
    finetune "$cbest" "$crun" 8000000
    model=models/experiments/finetune_clone_best_10x2.4_at$distance.zip
    cp "$crun/model.zip" "$model"
    cp "$crun/train_config.json" "$out/train_config_clone_best_at$distance.json"
    "$python" -m training.curves "$crun" --fine-tuning --out "$out/curves_clone_best_at${distance/./_}"
    bout=results/learning/imitation/best_10x2.4
    "$python" -m evaluation compare --policies reference "$(spec "$model")" --setups 10x2.4 --seeds 0-49 \
        --time-limit 10000 --engine compiled --workers 1 --no-progress --db "$bout/compare.db" \
        --out "$bout/finetuned_at$distance"
    ;;
*)
    echo "usage: $0 train|compare|checkpoint|confirm|best|across|curves|generalist|clone-best [1.8|2.4] [STEPS]" >&2
    exit 2
    ;;
esac
