#!/usr/bin/env bash
# Issue 13, session 9: clone the controller with a setup's confirmed best pair, with the chain flags in the input
# (policies/chain_flags.py) and the single-setup recipe (BC seeds 1000-1005, 3 DAgger rounds of 4 seeds, held-out
# 2000-2001); then it and the controller with the paper's pair and with that best pair on seeds 0-49, compiled
# engine, 10,000 s, the clone sampling its primitives; one DB per clone.
#   results/run_clone_flags.sh 10x2.4 0.0625 0.0078125 previous+flags+tests   # (2^-4, 2^-7), fig5_race_look/race.md
#   results/run_clone_flags.sh 10x1.8 0.125 0.015625 previous+flags+tests     # (2^-3, 2^-6)
#   results/run_clone_flags.sh 10x2.4 0.125 0.00390625 previous+flags paper   # session 10: the paper's pair itself
# An optional fifth argument names a clone of another pair than the first one made for that setup and memory
# (its folder results/learning/imitation/flags_NAME_NxD, its model models/clone_flags_NAME_behaviours_NxD.zip).
# MEMORY: previous+flags (whether a robot's HOLD began at the prey, the controller's Finished, and its tail test;
# `results/run_imitation.sh best-2.4-flags` made that one at (10, 2.4)) or previous+flags+tests (those and the
# controller's other two leave tests: previous neighbour lost, folded). Resumable: the comparison reuses the trials
# in its DB; training reruns unless the model exists.
set -euo pipefail
cd "$(dirname "$0")/.."
nxd=$1 pe=$2 pc=$3 memory=$4
case "$memory" in previous+flags) name=flags ;; previous+flags+tests) name=tests ;;
    *) echo "MEMORY must be previous+flags or previous+flags+tests, got $memory" >&2; exit 2 ;; esac
name=$name${5:+_$5}
out=results/learning/imitation/${name}_$nxd
model=models/clone_${name}_behaviours_$nxd.zip
if [ ! -f "$model" ]; then
    .venv/bin/python -m training.imitation --out "runs/clone_${name}_$nxd" --setups "$nxd" --pair "$pe" "$pc" \
        --memory "$memory"
    mkdir -p "$out"
    cp "runs/clone_${name}_$nxd/imitation.json" "$out/clone_${name}_training.json"
    cp "runs/clone_${name}_$nxd/model.zip" "$model"
fi
learned="policies.learned.from_file:path=$model,digest=sha256-$(sha256sum "$model" | cut -c1-12),deterministic=0"
# the controller the clone copies, beside `reference` (the paper's pair) unless it is that one: compare refuses a
# policy given twice
cloned="reference:p_explore_to_chain=$pe,p_chain_to_explore=$pc"
if [ "$(.venv/bin/python -c "from policies import PAPER_PAIR; print(PAPER_PAIR == ($pe, $pc))")" = True ]; then
    cloned=""
fi
.venv/bin/python -m evaluation compare --policies reference $cloned "$learned" --setups "$nxd" --seeds 0-49 \
    --time-limit 10000 --engine compiled --workers "${WORKERS:-1}" --no-progress --db "$out/compare.db" --out "$out"
