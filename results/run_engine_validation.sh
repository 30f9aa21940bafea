#!/usr/bin/env bash
# The compiled engine validated against the env engine (pymunk): docs/engine-validation.md (issue 12).
# Physics scenes, 75 paired trials on each of (5, 0.6), (5, 1.8), (10, 1.8), (20, 0.6), (20, 1.8) with their
# paper-best pairs (3,000 s each), and 30 Fig. 6 trials per engine for two parameter sets (N = 10, no prey, 2,000 s).
# One process (--workers 1) to keep the machine's load modest: about 40 min of one core, nearly all of it the env
# engine's trials. Resumable (results/engine_validation/).
set -euo pipefail
cd "$(dirname "$0")/.."
.venv/bin/python -m evaluation.engine_validation --db-dir results/engine_validation --out docs/engine-validation.md \
    --trials 75 --time-limit 3000 --fig6-trials 30 --fig6-time-limit 2000 --workers 1
