#!/usr/bin/env bash
# Issue 11, step 2: the explorer moves along the chain (paper 4: "an explorer moves along a chain towards its tail"):
# round each member to its far side from the neighbour it came from, going on only to a neighbour of that member;
# and Explore -> Chain (ii) read literally (prey_join_distance 0).
# Paired before/after on the calibration set: (10, 1.8) and (10, 2.4), the paper's pair, seeds 0-99, 10,000 s,
# compiled engine, strict and tolerant path test.
#   before: the controller of commit f8cb7d1 with the engine's tolerant path test of commit 43ea6be applied
#           (results/explore_along/tolerant_engine.patch: evaluation/ only; strict results unchanged by it)
#   after:  commit 43ea6be
# Run from the repository root: results/run_explore_along.sh   (about 20 min of one core)
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
PY="$ROOT/.venv/bin/python"
SWEEP="-m evaluation sweep --setups 10x1.8 10x2.4 --seeds 0-99 --time-limit 10000 --engine compiled --workers 1 --no-progress --policies reference"
OUT="$ROOT/results/explore_along"
run_at() {  # commit, patch or "", DB
    w=$(mktemp -d); git -C "$ROOT" worktree add -q --detach "$w" "$1"
    if [ -n "$2" ]; then git -C "$w" apply "$2"; fi
    (cd "$w" && PYTHONPATH="$w" "$PY" $SWEEP --db "$3")
    git -C "$ROOT" worktree remove --force "$w"
}
run_at f8cb7d1 "$OUT/tolerant_engine.patch" "$OUT/before.db"
run_at 43ea6be "" "$OUT/after.db"
(cd "$ROOT" && "$PY" -m evaluation paired "$OUT/before.db" "$OUT/after.db" --out "$OUT/paired.md")
