#!/usr/bin/env bash
# Failure classes of the reference controller with the paper's pair on the calibration set (issue 11, step 1).
# Resumable: rerun to continue. Code: the commit that adds this script (the code digest is in failures.md).
set -euo pipefail
cd "$(dirname "$0")/.."
.venv/bin/python -m evaluation failures --setups 10x1.8 10x2.4 --seeds 0-39 --time-limit 10000 \
    --out results/failures/baseline --workers 2
