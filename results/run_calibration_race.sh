#!/usr/bin/env bash
# Issue 11, step 3: calibrate the controller's unpublished distances and gains (policies/params.py) on the
# calibration set only: (10, 1.8) and (10, 2.4), the paper's pair (2^-3, 2^-8), seeds 0-99, 10,000 s trials.
# One joint F-Race over the candidates below (each within its plausible range), instances seed by seed, on the
# compiled engine (validated against pymunk in docs/engine-validation.md); the winner is then confirmed on the env.
# Resumable: rerun the same command; every trial is in results/calibration/race.db.
set -euo pipefail
cd "$(dirname "$0")/.."
P="p_explore_to_chain=0.125,p_chain_to_explore=0.00390625"
.venv/bin/python -m evaluation race --setups 10x1.8 10x2.4 --seeds 0-99 --joint --block 10 --first-test 20 \
    --db results/calibration/race.db --out results/calibration --workers 2 --engine compiled --policies \
    "reference:$P" \
    "reference:$P,prey_join_distance=0.375" \
    "reference:$P,orbit_radius=0.22" \
    "reference:$P,finished_reach=0.375" \
    "reference:$P,prey_join_distance=0.375,finished_reach=0.375" \
    "reference:$P,align_gain=1.0,spacing_deadband=0.0" \
    "reference:$P,tail_prey_pull=1.0" \
    "reference:$P,prey_join_distance=0.375,finished_reach=0.375,orbit_radius=0.22,align_gain=1.0,spacing_deadband=0.0"
