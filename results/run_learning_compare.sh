#!/usr/bin/env bash
# Issue 5's comparison: the reference controller (the paper's pair) against the shipped PPO models, each model on
# the setup it was trained for, seeds 0-9 (0-49 at D = 0.6, where trials are short), 10,000 s trials (the paper's),
# deterministic policies; policy seeds derived from the trial seeds. Each model is pinned by its file's digest, so
# a retrained model gets new trials. Resumable.
# The reference trials of (10, 1.2) and (10, 1.8) are those of results/controller_n10.db (issue 3, the same code
# version and seeds), copied in once so they are not rerun. At D = 0.6 the controller also runs with the stand-in
# pair that `paper-best` uses there, (1, 2^-1), the best we know for that distance (docs/reproduction.md).
set -euo pipefail
cd "$(dirname "$0")/.."
db=results/learning/compare.db
[[ -f $db ]] || cp results/controller_n10.db "$db"
reference="reference:p_explore_to_chain=0.125,p_chain_to_explore=0.004"
learned() {  # the evaluation spec of a shipped model, pinned by its digest
    local path="models/ppo_$1_10x$2.zip"
    echo "policies.learned.from_file:path=$path,digest=sha256-$(sha256sum "$path" | cut -c1-12)"
}
for d in 0.6 1.2 1.8; do
    extra=(); seeds=0-9
    [[ $d == 0.6 ]] && extra=("reference:p_explore_to_chain=1,p_chain_to_explore=0.5") && seeds=0-49
    .venv/bin/python -m evaluation compare --policies "$reference" "${extra[@]}" "$(learned wheels "$d")" \
        "$(learned behaviours "$d")" --setups "10x$d" --seeds "$seeds" --time-limit 10000 --db "$db" \
        --out "results/learning/10x$d" --workers "${WORKERS:-2}" --no-progress
done
