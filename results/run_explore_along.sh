#!/usr/bin/env bash
# Issue 11, step 2: the explorer moves along the chain (paper 4: "an explorer moves along a chain towards its tail"):
# round each member to its far side from the neighbour it came from, going on only to a neighbour of that member.
# Paired before/after on the calibration set: (10, 1.8) and (10, 2.4), the paper's pair, seeds 0-99, 10,000 s,
# compiled engine. "before" is the controller of commit f8cb7d1 (run from a worktree of it), "after" this one.
# Run from the repository root: results/run_explore_along.sh   (about 25 min of one core)
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
PY="$ROOT/.venv/bin/python"
SWEEP="-m evaluation sweep --setups 10x1.8 10x2.4 --seeds 0-99 --time-limit 10000 --engine compiled --workers 1 --no-progress"
OUT="$ROOT/results/explore_along"
mkdir -p "$OUT"
BEFORE=f8cb7d1
w=$(mktemp -d); git -C "$ROOT" worktree add -q --detach "$w" $BEFORE
(cd "$w" && PYTHONPATH="$w" "$PY" $SWEEP --policies reference --db "$OUT/before.db")
git -C "$ROOT" worktree remove --force "$w"
(cd "$ROOT" && "$PY" $SWEEP --policies reference --db "$OUT/after.db")
(cd "$ROOT" && "$PY" -m evaluation paired "$OUT/before.db" "$OUT/after.db" --out "$OUT/paired.md")
