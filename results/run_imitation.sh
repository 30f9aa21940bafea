#!/usr/bin/env bash
# Issue 13, first half: clone the reference controller at the behaviours level (docs/learning.md, Imitation).
#   results/run_imitation.sh train     # the three memories (previous primitive with DAgger; none and stack4 BC only)
#   results/run_imitation.sh compare   # the shipped clone against the controller with the paper's pair
#   results/run_imitation.sh floor     # the clone sampling with a probability floor, at (10, 1.8)
#   results/run_imitation.sh generalist          # session 7: one clone across the 18 setups
#   results/run_imitation.sh generalist-compare  # it against the controller on seeds 0-49 of every setup
#   results/run_imitation.sh generalist-best     # and against each raced setup's confirmed best pair
#   results/run_imitation.sh best-2.4            # session 8: a clone of the controller with (10, 2.4)'s best pair
#   results/run_imitation.sh best-2.4-floor      # it with a sampling floor, and why its paths break
#   results/run_imitation.sh best-2.4-flags      # session 9: the same recipe with the chain flags in the input
#   results/run_imitation.sh generalist-tests    # session 9: the generalist with the chain flags and leave tests
#   results/run_imitation.sh generalist-tests-compare  # it against the controller on seeds 0-49 of every setup
#   results/run_imitation.sh generalist-flags    # session 10: the generalist with the chain flags only
#   results/run_imitation.sh generalist-flags-compare  # it against the controller on seeds 0-49 of every setup
#   results/run_imitation.sh generalist-flags2   # session 11: the same with two learner-driven seeds a DAgger round
#   results/run_imitation.sh generalist-flags2-compare  # it against the controller on seeds 0-49 of every setup
#   results/run_imitation.sh generalist-small    # session 11: flags2 with a 128 x 128 network (a cheaper forward pass)
#   results/run_imitation.sh generalist-small-compare  # it against the controller on seeds 0-49 of every setup
#   results/run_imitation.sh generalist-tiny     # session 11: the same with a 64 x 64 network
#   results/run_imitation.sh generalist-tiny-compare   # it against the controller on seeds 0-49 of every setup
#   results/run_imitation.sh generalist-small-focus  # session 12: small with more learner-driven data at D >= 2.4
#   results/run_imitation.sh generalist-tiny-focus   # session 12: tiny with the same
#   results/run_imitation.sh generalist-small-focus-compare|generalist-tiny-focus-compare  # seeds 0-49 of every setup
#   SEED=1 results/run_imitation.sh generalist-small|generalist-small-focus   # session 13: the same recipe with
#       another network seed (initialisation, minibatch order, so the learner's own episodes too): variant
#       small_seed1 / small_focus_seed1, model in models/experiments/; its -compare and generalist-confirm likewise
#   results/run_imitation.sh generalist-small-pair   # session 14: small cloning the controller with (2^-6, 2^-8)
#   results/run_imitation.sh generalist-small-pair-compare  # it against the paper's-pair controller, seeds 0-49
#   results/run_imitation.sh generalist-small-pair-teacher [0-49|50-99]  # the controller with the pair it copies
#   results/run_imitation.sh generalist-small-mixed  # session 14: small-pair, the paper's pair labelling N = 20
#   results/run_imitation.sh generalist-small-mixed-compare  # it against the paper's-pair controller, seeds 0-49
#   results/run_imitation.sh generalist-tiny-mixed|generalist-tiny-mixed-compare  # session 15: the same, 64 x 64
#   results/run_imitation.sh generalist-best18 VARIANT  # models/generalist_VARIANT_behaviours.zip against each of
#                                                       # the 18 setups' confirmed best pair
#   results/run_imitation.sh generalist-confirm VARIANT # it against the paper's-pair controller on fresh seeds 50-99
#   results/run_imitation.sh generalist-fresh VARIANT   # session 15: the same on seeds 100-149
#   results/run_imitation.sh generalist-replicate-dbs VARIANT REPLICATE  # session 15: a replicate's DBs begun
#                                                       # with VARIANT's controller trials
#   results/run_imitation.sh teacher-screen  # session 16: the controller with five pairs on seeds 4000-4049, to
#                                            # choose a generalist's teacher (results/learning/pick_teacher_pair.py)
#   results/run_imitation.sh generalist-small-teacher  # session 16: small-pair cloning that teacher
#   results/run_imitation.sh generalist-small-teacher-total  # the same cloning the screen's most successful pair
#   results/run_imitation.sh generalist-tiny-teacher-total   # and that with the 64 x 64 network
#   results/run_imitation.sh controller-select VARIANT  # session 16: the controller on seeds 200-249 first
#   results/run_imitation.sh generalist-select VARIANT  # session 16: it against the controller on seeds 200-249,
#                                                       # to choose the replicate to ship (select_replicate.py)
#   results/run_imitation.sh generalist-small-teacher[-total]-compare  # the two on seeds 0-49
#   results/run_imitation.sh generalist-tiny-teacher-total-compare     # the 64 x 64 one on seeds 0-49
#   results/run_imitation.sh generalist-small-teacher-total-rerun  # session 17: that comparison under today's code
#   results/run_imitation.sh clone-wheels          # session 17: a clone at the wheels level (wheel speeds, LED)
#   results/run_imitation.sh clone-wheels-compare  # it against the paper's-pair controller, (10, 0.6)-(10, 2.4)
#   results/run_imitation.sh clone-wheels-bc       # the same recipe, behaviour cloning only (no DAgger), and its
#                                                  # comparison on the same seeds and DB
# One process at a time (one core). Training seeds are 1000-1029 (BC, DAgger) and 2000-2001 (held-out agreement);
# the comparison's seeds 0-9 are used by no training run. Resumable: compare reuses the trials in the DB.
set -euo pipefail
cd "$(dirname "$0")/.."
out=results/learning/imitation
db=$out/compare.db
clone=models/clone_behaviours_10x1.8.zip
generalist=models/generalist_behaviours.zip
ALL18="5x0.6 5x1.2 5x1.8 10x0.6 10x1.2 10x1.8 10x2.4 10x3.0 15x0.6 15x1.2 15x1.8 15x2.4 15x3.0 20x0.6 20x1.2 20x1.8"
ALL18="$ALL18 20x2.4 20x3.0"
# a sampled learned model's spec, pinned to its file's digest (as results/run_finetune.sh)
# (deterministic=0 unless a second argument says otherwise: a wheels model runs its mean actions, 1)
spec() { echo "policies.learned.from_file:path=$1,digest=sha256-$(sha256sum "$1" | cut -c1-12),deterministic=${2:-0}"; }
# a generalist variant's model: a replicate with another network seed (VARIANT_seedK) is an experiment
model_of() { case "$1" in *_seed*) echo "models/experiments/generalist_$1_behaviours.zip" ;;
                          *) echo "models/generalist_$1_behaviours.zip" ;; esac; }
# session 16: the teacher results/learning/pick_teacher_pair.py picks from the screen on seeds 4000-4049
teacher_pair() { .venv/bin/python results/learning/pick_teacher_pair.py | sed -n 's/^picked: //p'; }
# and the screened pair with the most successes over the 18 setups (session 16's second teacher)
most_successes_pair() { .venv/bin/python results/learning/pick_teacher_pair.py | sed -n 's/^most successes: //p'; }
# session 14: the pair results/learning/pick_generalist_pair.py picks for a generalist to clone, P(e->c) P(c->e)
picked_pair() { .venv/bin/python results/learning/pick_generalist_pair.py | sed -n 's/^picked: //p'; }
# and the paper's pair on the setups where the picked one did worse there, as training.imitation --setup-pairs
weaker_setups() { .venv/bin/python results/learning/pick_generalist_pair.py | sed -n 's/^.*as --setup-pairs: //p'; }
# a generalist variant as named with SEED=K (K != 0): VARIANT_seedK
seeded() { if [ "${SEED:-0}" = 0 ]; then echo "$1"; else echo "$1_seed$SEED"; fi; }
case "${1:-}" in
train)
    .venv/bin/python -m training.imitation --out runs/clone_prev_10x1.8 --memory previous
    .venv/bin/python -m training.imitation --out runs/clone_none_10x1.8 --memory none --dagger-rounds 0
    .venv/bin/python -m training.imitation --out runs/clone_stack4_10x1.8 --memory stack4 --dagger-rounds 0
    mkdir -p "$out/training"
    for run in prev none stack4; do cp "runs/clone_${run}_10x1.8/imitation.json" "$out/training/clone_${run}.json"; done
    .venv/bin/python -m training.imitation --out runs/clone_prev_10x1.8 --agreement-only  # per-switch agreement
    cp runs/clone_prev_10x1.8/agreement.json "$out/training/clone_prev_agreement.json"
    cp runs/clone_prev_10x1.8/model.zip "$clone"
    ;;
compare)
    # the paper's pair exactly (policies.PAPER_PAIR: 2^-3, 2^-8); the clone samples its primitives (deterministic=0),
    # seeded by the trial's policy seed
    reference="reference:p_explore_to_chain=0.125,p_chain_to_explore=0.00390625"
    learned=$(spec "$clone")
    for setup in "10x1.8 0-9" "10x0.6 0-4"; do
        read -r nxd seeds <<< "$setup"
        .venv/bin/python -m evaluation compare --policies "$reference" "$learned" --setups "$nxd" --seeds "$seeds" \
            --time-limit 10000 --db "$db" --out "$out/$nxd" --workers 1 --no-progress
    done
    ;;
floor)
    # primitives under probability 0.002 never drawn (half of P(c->e), so that leaving a chain stays possible).
    # The sampling floor was added to policies/learned.py after the comparison above had run, which changed the code
    # version, so its trials are in a DB of their own (the controller's code is the same; the clone's differs by
    # the floor only)
    learned=$(spec "$clone")
    .venv/bin/python -m evaluation compare --policies "$learned,min_probability=0.002" --setups 10x1.8 --seeds 0-9 \
        --time-limit 10000 --db "$out/floor.db" --out "$out/floor" --workers 1 --no-progress
    ;;
fresh)
    # session 5: the floored clone on fresh seeds against today's controller (since the explore change), compiled
    # engine; made by commit 0cc4d3e (run from a worktree of it to resume)
    learned=$(spec "$clone")
    .venv/bin/python -m evaluation compare --policies reference "$learned,min_probability=0.002" \
        --setups 10x1.8 10x2.4 --seeds 10-49 --time-limit 10000 --engine compiled --workers 1 --no-progress \
        --db "$out/compiled_seeds10-49/compare.db" --out "$out/compiled_seeds10-49"
    ;;
along)
    # session 5: a clone of today's controller (explore 'along'), trained at commit 6c70450, against the controller on
    # the compiled engine, sampled and with the floor 0.002, seeds 0-49
    along=models/clone_along_behaviours_10x1.8.zip
    .venv/bin/python -m training.imitation --out runs/clone_along_10x1.8 --memory previous
    cp runs/clone_along_10x1.8/model.zip "$along"
    mkdir -p "$out/along"
    cp runs/clone_along_10x1.8/imitation.json "$out/along/clone_along_training.json"
    learned=$(spec "$along")
    .venv/bin/python -m evaluation compare --policies reference "$learned" "$learned,min_probability=0.002" \
        --setups 10x1.8 10x2.4 --seeds 0-49 --time-limit 10000 --engine compiled --workers 2 --no-progress \
        --db "$out/along/compare.db" --out "$out/along"
    ;;
generalist)
    # session 7: one clone of today's controller (the look round the nest; the paper's pair) across all 18 setups,
    # issue 13's generalist by cloning: each seed on every setup (BC seed 1000, DAgger 1001-1003, held-out 2000),
    # every 4th step kept. Trained at commit 06eaa54 (see docs/learning.md)
    .venv/bin/python -m training.imitation --out runs/generalist --setups $ALL18 --bc-seeds 1000 --dagger-seeds 1 \
        --every 4 --memory previous
    mkdir -p "$out/generalist"
    cp runs/generalist/imitation.json "$out/generalist/generalist_training.json"
    cp runs/generalist/model.zip "$generalist"
    ;;
generalist-compare)
    # the generalist (sampling its primitives) against the controller with the paper's pair, seeds 0-49 of each of
    # the 18 setups, compiled engine; resumable
    learned=$(spec "$generalist")
    .venv/bin/python -m evaluation compare --policies reference "$learned" --setups $ALL18 --seeds 0-49 \
        --time-limit 10000 --engine compiled --workers "${WORKERS:-1}" --no-progress \
        --db "$out/generalist/compare.db" --out "$out/generalist"
    ;;
generalist-best)
    # the generalist against the controller with each setup's confirmed best pair (results/fig5_race_look/race.md,
    # "Confirmed leaders", session 7: the setups the race had finished), the same seeds and DB; the generalist's
    # trials are the ones generalist-compare stored
    learned=$(spec "$generalist")
    R="reference:p_explore_to_chain"
    for best in "10x1.8 0.125 0.015625" "10x2.4 0.0625 0.0078125" "5x0.6 0.00390625 0.0009765625" \
                "10x0.6 0.001953125 0.0009765625" "15x0.6 0.00390625 0.0009765625" "20x0.6 0.0625 0.001953125" \
                "5x1.2 0.015625 0.0078125" "10x1.2 0.001953125 0.00390625" "15x1.2 0.25 0.0009765625"; do
        read -r nxd pe pc <<< "$best"
        .venv/bin/python -m evaluation compare --policies "$R=$pe,p_chain_to_explore=$pc" "$learned" --setups "$nxd" \
            --seeds 0-49 --time-limit 10000 --engine compiled --workers "${WORKERS:-1}" --no-progress \
            --db "$out/generalist/compare.db" --out "$out/generalist/best_$nxd"
    done
    ;;
generalist-best18)
    # session 11: a generalist against the controller with each of the 18 setups' confirmed best pair
    # (results/fig5_race_look/best_pairs.py: rank 1 of the Fig. 5 table), seeds 0-49, in the DB of its
    # generalist-VARIANT-compare (the generalist's trials reused)
    variant=${2:?usage: $0 generalist-best18 VARIANT (flags, flags2, small, ...)}
    model=models/generalist_${variant}_behaviours.zip
    learned=$(spec "$model")
    .venv/bin/python results/fig5_race_look/best_pairs.py | while read -r nxd pe pc; do
        .venv/bin/python -m evaluation compare --policies "reference:p_explore_to_chain=$pe,p_chain_to_explore=$pc" \
            "$learned" --setups "$nxd" --seeds 0-49 --time-limit 10000 --engine compiled --workers "${WORKERS:-1}" \
            --no-progress --db "$out/generalist_$variant/compare.db" --out "$out/generalist_$variant/best_$nxd"
    done
    ;;
generalist-replicate-dbs)
    # session 15: a replicate's comparison DBs begun as copies of VARIANT's compare.db, confirm.db, fresh.db (and
    # session 16's select.db) with
    # only the paper's-pair controller's trials kept (the same code digest, so they are reused, not rerun); a DB that
    # exists is left alone. Then its -compare, generalist-confirm (with DB=.../confirm.db) and generalist-fresh
    from=${2:?usage: $0 generalist-replicate-dbs VARIANT REPLICATE (small_mixed small_mixed_seed1)}
    to=${3:?usage: $0 generalist-replicate-dbs VARIANT REPLICATE (small_mixed small_mixed_seed1)}
    mkdir -p "$out/generalist_$to"
    for name in compare.db confirm.db fresh.db select.db; do
        src=$out/generalist_$from/$name dst=$out/generalist_$to/$name
        [ -f "$src" ] && [ ! -f "$dst" ] || continue
        sqlite3 "file:$src?mode=ro" "vacuum into '$dst'"
        sqlite3 "$dst" "pragma foreign_keys=on; delete from trials where policy != 'reference'; vacuum"
    done
    ;;
controller-select)
    # session 16: the paper's-pair controller alone on the selection seeds 200-249, in VARIANT's select.db, before
    # its replicates' DBs are begun from it (generalist-replicate-dbs) and they run there side by side
    variant=${2:?usage: $0 $1 VARIANT (small_teacher)}
    .venv/bin/python -m evaluation compare --policies reference --setups $ALL18 --seeds 200-249 --time-limit 10000 \
        --engine compiled --workers "${WORKERS:-2}" --no-progress --db "$out/generalist_$variant/select.db" \
        --out "$out/generalist_$variant/controller200-249"
    ;;
generalist-confirm|generalist-fresh|generalist-select)
    # session 11 (confirm): a generalist against the controller with the paper's pair on seeds 50-99 of every setup
    # (no model was chosen on them), in the DB of its generalist-VARIANT-compare or in DB (session 12's tiny_focus:
    # DB=results/learning/imitation/generalist_tiny_focus/confirm.db, begun with the controller's trials only, so that
    # it ran beside the compare); session 15 (fresh): the same on seeds 100-149, which no model, pair or variant was
    # chosen on (session 14 chose the mixed variant after seeing seeds 0-99), in fresh.db or in DB; session 16
    # (select): the same on seeds 200-249, to choose a recipe's replicate to ship before its comparison seeds run
    variant=${2:?usage: $0 $1 VARIANT (flags, small, tiny, small_mixed, ...)}
    model=$(model_of "$variant")
    learned=$(spec "$model")
    seeds=50-99 db=${DB:-$out/generalist_$variant/compare.db}
    [ "$1" = generalist-fresh ] && seeds=100-149 db=${DB:-$out/generalist_$variant/fresh.db}
    [ "$1" = generalist-select ] && seeds=200-249 db=${DB:-$out/generalist_$variant/select.db}
    .venv/bin/python -m evaluation compare --policies reference "$learned" --setups $ALL18 --seeds "$seeds" \
        --time-limit 10000 --engine compiled --workers "${WORKERS:-1}" --no-progress \
        --db "$db" --out "$out/generalist_$variant/seeds$seeds"
    ;;
best-2.4)
    # session 8: the single-setup recipe (BC seeds 1000-1005, 3 DAgger rounds of 4 seeds, held-out 2000-2001) at
    # (10, 2.4), cloning the controller with that setup's confirmed best pair (2^-4, 2^-7) (results/fig5_race_look/
    # race.md) instead of the paper's; then it, the controller with the paper's pair and with the best pair, seeds
    # 0-49, its own DB
    best=models/clone_best_behaviours_10x2.4.zip
    .venv/bin/python -m training.imitation --out runs/clone_best_10x2.4 --setups 10x2.4 --pair 0.0625 0.0078125
    cp runs/clone_best_10x2.4/model.zip "$best"
    mkdir -p "$out/best_10x2.4"
    cp runs/clone_best_10x2.4/imitation.json "$out/best_10x2.4/clone_best_training.json"
    learned=$(spec "$best")
    .venv/bin/python -m evaluation compare --policies reference \
        "reference:p_explore_to_chain=0.0625,p_chain_to_explore=0.0078125" "$learned" --setups 10x2.4 --seeds 0-49 \
        --time-limit 10000 --engine compiled --workers "${WORKERS:-1}" --no-progress \
        --db "$out/best_10x2.4/compare.db" --out "$out/best_10x2.4"
    ;;
best-2.4-floor)
    # session 8: the same clone with a sampling floor of half its P(c->e) (2^-8: no primitive under it is drawn;
    # the rule of the floor above, half of the copied pair's P(c->e), fixed before the run), the same seeds and DB;
    # then why its paths break (env path, seeds 0-5, 6,000 s)
    best=models/clone_best_behaviours_10x2.4.zip
    learned=$(spec "$best")
    .venv/bin/python -m evaluation compare --policies reference \
        "reference:p_explore_to_chain=0.0625,p_chain_to_explore=0.0078125" "$learned" "$learned,min_probability=0.00390625" \
        --setups 10x2.4 --seeds 0-49 --time-limit 10000 --engine compiled --workers 1 --no-progress \
        --db "$out/best_10x2.4/compare.db" --out "$out/best_10x2.4/floor"
    for floor in "" ",min_probability=0.00390625"; do
        .venv/bin/python -m evaluation failures --policy "$learned$floor" --setups 10x2.4 --seeds 0-5 --time-limit 6000 \
            --out "$out/best_10x2.4/failures${floor:+_floor}" --workers 1
    done
    ;;
best-2.4-flags)
    # session 9: the best-2.4 recipe with the chain flags in the input (--memory previous+flags: whether a robot's
    # HOLD began at the prey, the controller's Finished, and the controller's tail test; policies/chain_flags.py),
    # then it and the two controllers on seeds 0-49, a DB of its own (the code digest changed); the same commands as
    # session 9 ran here, now in run_clone_flags.sh
    bash results/run_clone_flags.sh 10x2.4 0.0625 0.0078125 previous+flags
    ;;
generalist-tests|generalist-flags|generalist-flags2|generalist-small|generalist-tiny|generalist-small-focus|\
generalist-tiny-focus|generalist-small-pair|generalist-small-mixed|generalist-tiny-mixed|generalist-small-teacher|\
generalist-small-teacher-total|generalist-tiny-teacher-total)
    # session 9 (tests): the generalist's recipe with the chain flags and the leave tests in the input
    # (policies/chain_flags.py); session 10 (flags): with the chain flags only, as the (10, 2.4) flags clone;
    # session 11 (flags2): flags with twice the learner-driven data (DAgger seeds 1001-1006 instead of 1001-1003);
    # (small): flags2 with two hidden layers of 128 instead of 256, a quarter of the forward pass's multiply-adds;
    # (tiny): with two of 64. small and tiny were stopped after their first DAgger round (the session's time; flags2
    # was stopped after BC), so they run one round here: the same seeds, data and fits as the first two rounds of
    # three (each round's recording and fit are seeded by the round); session 12 (small-focus, tiny-focus): small
    # and tiny with two more learner-driven episodes (seeds 1003-1004) on each D >= 2.4 setup, where they fall short:
    # the same BC and the same first four seeds' episodes as small and tiny, plus those. Run side by side on the 23 GB
    # machine, small-focus was killed for memory (16.5 GB resident, tiny-focus 7.9 GB) near its round's end, when the
    # agreement on the learner's 9.6 M unthinned rows ran as one forward pass; that pass now goes 65,536 rows at a
    # time (about 1 KB a row less at 128 x 128), not yet rerun; session 14 (small-pair): small cloning the controller
    # with (2^-6, 2^-8) instead of the paper's pair, the pair with the most successes over the 18 setups on the
    # race's seeds 1000-1009, which every pair ran (results/learning/pick_generalist_pair.py); it took flags'
    # DAgger schedule (three rounds of one seed, 1001-1003), not small's one round of two: a slip, kept as run;
    # (small-mixed): small-pair with the paper's pair labelling the setups where the picked pair did worse on those
    # seeds (20x1.8, 20x2.4, 20x3.0), the same schedule as small-pair; session 15 (tiny-mixed): small-mixed with the
    # 64 x 64 network, whose trial costs less than twice the controller's (128 x 128: 2.05x); session 16
    # (small-teacher): small-pair's recipe cloning the pair pick_teacher_pair.py picks from the screen by its rule,
    # (2^-4, 2^-8); (small-teacher-total): the same cloning the screen's pair with the most successes, (2^-5, 2^-8);
    # (tiny-teacher-total): that with the 64 x 64 network
    variant=${1#generalist-}; variant=${variant//-/_}
    memory=previous+flags; [ "$variant" = tests ] && memory=previous+flags+tests
    dagger_seeds=1; rounds=3; focus=()
    case "$variant" in flags2) dagger_seeds=2 ;; small|tiny) dagger_seeds=2; rounds=1 ;; esac
    case "$variant" in *_focus) dagger_seeds=2; rounds=1
        focus=(--focus-setups 10x2.4 15x2.4 20x2.4 10x3.0 15x3.0 20x3.0 --focus-seeds 2) ;; esac
    net_arch="256 256"; case "$variant" in small*) net_arch="128 128" ;; tiny*) net_arch="64 64" ;; esac
    pair=(); [ "$variant" = small_pair ] && pair=(--pair $(picked_pair))
    case "$variant" in *_mixed) pair=(--pair $(picked_pair) --setup-pairs $(weaker_setups)) ;; esac
    [ "$variant" = small_teacher ] && pair=(--pair $(teacher_pair))
    case "$variant" in *_teacher_total) pair=(--pair $(most_successes_pair)) ;; esac
    variant=$(seeded "$variant")  # after the recipe, which the seed does not change
    .venv/bin/python -m training.imitation --out "runs/generalist_$variant" --setups $ALL18 --bc-seeds 1000 \
        --dagger-rounds "$rounds" --dagger-seeds "$dagger_seeds" --every 4 --memory "$memory" --net-arch $net_arch \
        "${focus[@]}" "${pair[@]}" --seed "${SEED:-0}"
    mkdir -p "$out/generalist_$variant"
    cp "runs/generalist_$variant/imitation.json" "$out/generalist_$variant/generalist_${variant}_training.json"
    cp "runs/generalist_$variant/model.zip" "$(model_of "$variant")"
    ;;
generalist-tests-compare|generalist-flags-compare|generalist-flags2-compare|generalist-small-compare|\
generalist-tiny-compare|generalist-small-focus-compare|generalist-tiny-focus-compare|generalist-small-pair-compare|\
generalist-small-mixed-compare|generalist-tiny-mixed-compare|generalist-small-teacher-compare|\
generalist-small-teacher-total-compare|generalist-tiny-teacher-total-compare)
    # it against the controller with the paper's pair, seeds 0-49 of each of the 18 setups, compiled engine; its own
    # DB (the code digest changed since generalist-compare); resumable. The focus variants' DBs began as copies of
    # generalist_small's with only the controller's trials kept (the same code digest: they are reused)
    variant=${1#generalist-}; variant=${variant%-compare}; variant=${variant//-/_}
    variant=$(seeded "$variant")
    model=$(model_of "$variant")
    learned=$(spec "$model")
    .venv/bin/python -m evaluation compare --policies reference "$learned" --setups $ALL18 --seeds 0-49 \
        --time-limit 10000 --engine compiled --workers "${WORKERS:-1}" --no-progress \
        --db "$out/generalist_$variant/compare.db" --out "$out/generalist_$variant"
    ;;
generalist-small-teacher-total-rerun)
    # session 17: that comparison (seeds 0-49) again under today's code (policies/learned_kernels.py's first layer
    # sped up, the same bits), into a DB of its own (a DB holds one code version); then, trial by trial against the
    # first run, results/learning/same_trials.py (it should find every trial the same); and so the 128 x 128
    # generalist that meets the (10, 1.8) and (10, 2.4) targets (session 14's network seed 1) there
    for rerun in "generalist_small_teacher_total models/generalist_small_teacher_total_behaviours.zip $ALL18" \
                 "generalist_small_pair_seed1 models/experiments/generalist_small_pair_seed1_behaviours.zip 10x1.8 10x2.4"; do
        read -r name model setups <<< "$rerun"
        dir=$out/$name
        .venv/bin/python -m evaluation compare --policies reference "$(spec "$model")" --setups $setups --seeds 0-49 \
            --time-limit 10000 --engine compiled --workers "${WORKERS:-1}" --no-progress \
            --db "$dir/rerun_s17/compare.db" --out "$dir/rerun_s17"
        .venv/bin/python results/learning/same_trials.py "$dir/compare.db" "$dir/rerun_s17/compare.db" \
            | tee "$dir/rerun_s17/same_trials.txt"
    done
    ;;
clone-wheels)
    # session 17: the paper's-pair controller cloned at the wheels level (`--level wheels`: its wheel speeds and LED
    # scores, the env's own Box(6) actions) at (10, 1.8), the recipe of the shipped behaviours clone (BC on seeds
    # 1000-1005, 3 DAgger rounds of 4 learner-driven episodes, held-out 2000-2001), no memory (a wheels card reads no
    # previous primitive; the compiled engine runs no frame stack), two hidden layers of 128
    wheels=models/clone_wheels_10x1.8.zip
    .venv/bin/python -m training.imitation --out runs/clone_wheels_10x1.8 --setups 10x1.8 --level wheels \
        --memory none --net-arch 128 128 2>&1 | tee runs/clone_wheels_10x1.8.log
    mkdir -p "$out/clone_wheels"
    cp runs/clone_wheels_10x1.8/imitation.json "$out/clone_wheels/clone_wheels_training.json"
    cp runs/clone_wheels_10x1.8.log "$out/clone_wheels/clone_wheels_training.log"
    cp runs/clone_wheels_10x1.8/model.zip "$wheels"
    ;;
clone-wheels-compare)
    # it (its mean actions, deterministic=1: the compiled engine samples no wheels actions) against the controller
    # with the paper's pair at (10, 0.6), (10, 1.2), (10, 1.8), (10, 2.4), seeds 0-49, compiled engine
    wheels=models/clone_wheels_10x1.8.zip
    learned=$(spec "$wheels" 1)
    .venv/bin/python -m evaluation compare --policies reference "$learned" --setups 10x0.6 10x1.2 10x1.8 10x2.4 \
        --seeds 0-49 --time-limit 10000 --engine compiled --workers "${WORKERS:-1}" --no-progress \
        --db "$out/clone_wheels/compare.db" --out "$out/clone_wheels"
    ;;
clone-wheels-bc)
    # session 17: clone-wheels without its DAgger rounds (its held-out LED agreement fell with each round, 99.78 %
    # after BC to 97.12 % after three), then against the controller on clone-wheels-compare's seeds, in its DB (the
    # controller's trials reused)
    bc=models/experiments/clone_wheels_bc_10x1.8.zip
    .venv/bin/python -m training.imitation --out runs/clone_wheels_bc_10x1.8 --setups 10x1.8 --level wheels \
        --memory none --net-arch 128 128 --dagger-rounds 0 2>&1 | tee runs/clone_wheels_bc_10x1.8.log
    cp runs/clone_wheels_bc_10x1.8/imitation.json "$out/clone_wheels/clone_wheels_bc_training.json"
    cp runs/clone_wheels_bc_10x1.8/model.zip "$bc"
    learned=$(spec "$bc" 1)
    .venv/bin/python -m evaluation compare --policies reference "$learned" --setups 10x0.6 10x1.2 10x1.8 10x2.4 \
        --seeds 0-49 --time-limit 10000 --engine compiled --workers "${WORKERS:-1}" --no-progress \
        --db "$out/clone_wheels/compare.db" --out "$out/clone_wheels/bc"
    ;;
teacher-screen)
    # session 16: the controller with the paper's pair and four others, P(e->c) 2^-4, 2^-5, 2^-6 with the paper's
    # P(c->e), and (2^-3, 2^-7), on seeds 4000-4049 of every setup, which no comparison, race or training run uses;
    # results/learning/pick_teacher_pair.py then picks one teacher for a generalist by a rule fixed before this ran
    policies=(reference)
    for pair in "0.0625 0.00390625" "0.03125 0.00390625" "0.015625 0.00390625" "0.125 0.0078125"; do
        read -r pe pc <<< "$pair"; policies+=("reference:p_explore_to_chain=$pe,p_chain_to_explore=$pc")
    done
    .venv/bin/python -m evaluation compare --policies "${policies[@]}" --setups $ALL18 --seeds 4000-4049 \
        --time-limit 10000 --engine compiled --workers "${WORKERS:-2}" --no-progress \
        --db "$out/teacher_screen/screen.db" --out "$out/teacher_screen"
    ;;
generalist-small-pair-teacher)
    # session 14: the controller with the pair that generalist copies, beside the paper's pair and it, seeds 0-49
    # and 50-99 in its two DBs (the trials of the compares above reused); one seed set with a second argument
    learned=$(spec "$(model_of small_pair)")
    read -r pe pc <<< "$(picked_pair)"
    teacher="reference:p_explore_to_chain=$pe,p_chain_to_explore=$pc"
    dir=$out/generalist_small_pair
    for seeds in ${2:-0-49 50-99}; do
        db=$dir/compare.db; report=$dir/teacher; [ "$seeds" = 50-99 ] && db=$dir/confirm.db report=$dir/teacher/seeds50-99
        .venv/bin/python -m evaluation compare --policies reference "$teacher" "$learned" --setups $ALL18 \
            --seeds "$seeds" --time-limit 10000 --engine compiled --workers "${WORKERS:-1}" --no-progress \
            --db "$db" --out "$report"
    done
    ;;
*)
    echo "usage: $0 train|compare|floor|fresh|along|generalist|generalist-compare|generalist-best|best-2.4|best-2.4-floor|best-2.4-flags|generalist-tests|generalist-tests-compare|generalist-flags|generalist-flags-compare|generalist-flags2|generalist-flags2-compare|generalist-small|generalist-small-compare|generalist-tiny|generalist-tiny-compare|generalist-small-focus|generalist-tiny-focus|generalist-small-focus-compare|generalist-tiny-focus-compare|generalist-small-pair|generalist-small-pair-compare|generalist-small-pair-teacher|generalist-small-mixed|generalist-small-mixed-compare|generalist-tiny-mixed|generalist-tiny-mixed-compare|generalist-best18 VARIANT|generalist-confirm VARIANT|generalist-fresh VARIANT|generalist-replicate-dbs VARIANT REPLICATE|teacher-screen|generalist-small-teacher[-total]|generalist-small-teacher[-total]-compare|generalist-tiny-teacher-total[-compare]|controller-select VARIANT|generalist-select VARIANT" >&2
    exit 2
    ;;
esac
