#!/usr/bin/env bash
# Issue 11: route 1 of the parallel chains (a robot back at the nest from a chain it left sees only the nest and
# starts a second chain there). Paper 4: "A robot that finds the nest tries to follow an existing chain. If there
# is no chain, it will, with probability P(e->c) per time step, start a new chain itself" and "In case a robot
# becomes an explorer by leaving a chain, it moves back to the nest from where it can then start to follow a
# different chain". `nest_look_steps` (unpublished, plausible 0-160 control steps, about 80 = one orbit at 0.30 m):
# a robot back at the nest passes round it that long before it may start a chain.
# Calibration set only: (10, 1.8) and (10, 2.4), the paper's pair, seeds 0-99, 10,000 s, compiled engine; one DB
# per value (0 = the controller before), each paired by seed against 0 (`evaluation paired`).
# Run from the repository root: results/run_nest_look_along.sh [VALUE ...]   (default: 0 40 80 120 160; about
# 2-3 min of a core each)
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
PY="${PY:-$ROOT/.venv/bin/python}"
OUT="$ROOT/results/nest_look"
cd "$ROOT"
for v in "${@:-0 40 80 120 160}"; do
    for value in $v; do
        "$PY" -m evaluation sweep --setups 10x1.8 10x2.4 --seeds 0-99 --time-limit 10000 --engine compiled \
            --workers 1 --no-progress --policies "reference:nest_look_steps=$value" --db "$OUT/look_$value.db"
        if [ "$value" != 0 ]; then
            "$PY" -m evaluation paired "$OUT/look_0.db" "$OUT/look_$value.db" --out "$OUT/paired_$value.md"
        fi
    done
done
