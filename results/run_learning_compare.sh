#!/usr/bin/env bash
# Issue 5's comparison: the reference controller (the paper's pair) against the shipped PPO models, each model on
# the setup it was trained for, seeds 0-9, 10,000 s trials (the paper's), deterministic policies; policy seeds
# derived from the trial seeds. Resumable.
# The reference trials of (10, 1.2) and (10, 1.8) are those of results/controller_n10.db (issue 3, the same code
# version and seeds), copied in once so they are not rerun. At D = 0.6 the controller also runs with the stand-in
# pair that `paper-best` uses there, (1, 2^-1), the best we know for that distance (docs/reproduction.md).
set -euo pipefail
cd "$(dirname "$0")/.."
db=results/learning/compare.db
[[ -f $db ]] || cp results/controller_n10.db "$db"
reference="reference:p_explore_to_chain=0.125,p_chain_to_explore=0.004"
for d in 0.6 1.2 1.8; do
    extra=(); [[ $d == 0.6 ]] && extra=("reference:p_explore_to_chain=1,p_chain_to_explore=0.5")
    .venv/bin/python -m evaluation compare --policies "$reference" "${extra[@]}" \
        "policies.learned.from_file:path=models/ppo_wheels_10x$d.zip" \
        "policies.learned.from_file:path=models/ppo_behaviours_10x$d.zip" \
        --setups "10x$d" --seeds 0-9 --time-limit 10000 --db "$db" --out "results/learning/10x$d" \
        --workers "${WORKERS:-2}" --no-progress
done
