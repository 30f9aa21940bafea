#!/usr/bin/env bash
# A stated reduction of the `paper-best` preset (docs/reproduction.md): 10 trials (seeds 0-9) of 10,000 s for the
# setups with D <= 1.8, each with the pair paper-best uses for its distance. Resumable: rerun to continue.
set -euo pipefail
cd "$(dirname "$0")/.."
db=results/paper_best_reduced.db
py=.venv/bin/python
$py -m evaluation sweep --policies "reference:p_explore_to_chain=1.0,p_chain_to_explore=0.5" \
    --setups 5x0.6 10x0.6 15x0.6 20x0.6 --seeds 0-9 --db $db --workers 2 --no-progress
$py -m evaluation sweep --policies "reference:p_explore_to_chain=0.5,p_chain_to_explore=0.0625" \
    --setups 5x1.2 10x1.2 15x1.2 20x1.2 --seeds 0-9 --db $db --workers 2 --no-progress
$py -m evaluation sweep --policies "reference:p_explore_to_chain=0.125,p_chain_to_explore=0.00390625" \
    --setups 5x1.8 10x1.8 15x1.8 20x1.8 --seeds 0-9 --db $db --workers 2 --no-progress
