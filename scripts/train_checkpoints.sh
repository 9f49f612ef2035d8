#!/usr/bin/env bash
# Reproduces the shipped model files src/asr_policy/checkpoints/<method>.pt: collects expert
# episodes on apartment and two_room training scenes (never a validation or test scene), builds the
# two datasets (skeleton3d graphs, and voronoi2d graphs for "no topology"), trains the four models,
# chooses each model's step by closed-loop episodes on apartment validation scenes (asr_select) and
# copies the chosen policy files into the package. Every stage goes on where it stopped: the
# collections and selections with --resume, the trainings from their model.pt; a finished dataset
# file is kept.
#   scripts/train_checkpoints.sh [collect|datasets|train|select|ship|all] [WORK_FOLDER (default runs/checkpoints)]
# Settings: the reduced profile, 10 % exploration noise, APARTMENTS (200) apartment episodes with a
# 300-frame budget and TWO_ROOMS (100) two_room episodes with a 200-frame budget per graph kind, STEPS
# (8000) IQL steps, the steps SELECT_STEPS (2000 4000 6000 8000) run on SELECT_SCENES (6) apartment
# validation scenes with a SELECT_BUDGET (400, Table I's apartment budget) frame budget, one thread per process.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
STAGE=${1:-all}
WORK=${2:-runs/checkpoints}
APARTMENTS=${APARTMENTS:-200}
TWO_ROOMS=${TWO_ROOMS:-100}
STEPS=${STEPS:-8000}
SELECT_STEPS=${SELECT_STEPS:-2000 4000 6000 8000}
SELECT_SCENES=${SELECT_SCENES:-6}
SELECT_BUDGET=${SELECT_BUDGET:-400}
METHODS=(learned learned_no_mmd learned_no_topology learned_no_injection)
case "$STAGE" in
    collect|datasets|train|select|ship|all) ;;
    -h|--help) sed -n '2,13p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "train_checkpoints.sh: unknown stage '$STAGE'; choose collect, datasets, train, select, ship or all." >&2
       exit 2 ;;
esac
"$ROOT/scripts/setup.sh"
# shellcheck source=/dev/null
source "$ROOT/scripts/env.sh"
cd "$ROOT"
COLLECT=(--first 0 --epsilon 0.1 --dataset-only --profile reduced --jobs 2 --threads 1 --resume)

collect() {  # episode k of a family runs on its training scene k, with seed k
    for kind in skeleton3d voronoi2d; do
        asr_collect --episodes "$APARTMENTS" --scene apartment --budget 300 "${COLLECT[@]}" \
            --param "skeleton:graph_kind:=$kind" --output "$WORK/bags_$kind/apartment"
        asr_collect --episodes "$TWO_ROOMS" --scene two_room --budget 200 "${COLLECT[@]}" \
            --param "skeleton:graph_kind:=$kind" --output "$WORK/bags_$kind/two_room"
    done
}

datasets() {
    for kind in skeleton3d voronoi2d; do
        [ -f "$WORK/$kind.npz" ] ||
            asr_dataset "$WORK/bags_$kind/apartment" "$WORK/bags_$kind/two_room" --output "$WORK/$kind.npz"
    done
}

train_one() {  # METHOD DATASET FLAGS...
    local method=$1 dataset=$2 resume=()
    shift 2
    [ -f "$WORK/$method/model.pt" ] && resume=(--resume)
    asr_train "$WORK/$dataset.npz" --output "$WORK/$method" --steps "$STEPS" --checkpoint-every 1000 \
        --threads 1 "${resume[@]}" "$@"
}

train() {
    # two at a time, one thread each: the 2-core machine's best throughput
    train_one learned skeleton3d > "$WORK/learned.log" 2>&1 &
    train_one learned_no_mmd skeleton3d --no-mmd > "$WORK/learned_no_mmd.log" 2>&1 &
    wait -n; wait -n
    train_one learned_no_topology voronoi2d > "$WORK/learned_no_topology.log" 2>&1 &
    train_one learned_no_injection skeleton3d --no-injection > "$WORK/learned_no_injection.log" 2>&1 &
    wait -n; wait -n
    tail -n 6 "$WORK"/learned*.log
}

select_steps() {
    local method
    for method in "${METHODS[@]}"; do
        # shellcheck disable=SC2086  # SELECT_STEPS is a list of steps
        asr_select "$WORK/$method" --method "$method" --steps $SELECT_STEPS --scene apartment \
            --scenes "$SELECT_SCENES" --seeds 1 --budget "$SELECT_BUDGET" --profile reduced --jobs 2 --threads 1 \
            --resume --output "$WORK/select/$method"
    done
}

ship() {
    for method in "${METHODS[@]}"; do
        cp "$WORK/select/$method/policy.pt" "src/asr_policy/checkpoints/$method.pt"
    done
    ls -l src/asr_policy/checkpoints
}

mkdir -p "$WORK" src/asr_policy/checkpoints
case "$STAGE" in
    collect) collect ;;
    datasets) datasets ;;
    train) train ;;
    select) select_steps ;;
    ship) ship ;;
    all) collect; datasets; train; select_steps; ship ;;
esac
