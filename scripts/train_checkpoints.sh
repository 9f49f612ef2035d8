#!/usr/bin/env bash
# Reproduces the shipped model files src/asr_policy/checkpoints/<method>.pt: collects expert
# episodes on two_room training scenes (never a test scene), builds the two datasets
# (skeleton3d graphs, and voronoi2d graphs for "no topology"), trains the four models and
# copies their policy files into the package. Each stage skips what it has finished (a bag
# folder with its episodes.json, a dataset file; training resumes), so a stopped run goes on
# (remove the bags of an interrupted collection first: asr_collect never overwrites a bag).
#   scripts/train_checkpoints.sh [collect|datasets|train|ship|all] [WORK_FOLDER (default runs/checkpoints)]
# Settings: the reduced profile, 10 % exploration noise, 200-frame budget,
# EPISODES3D (44) and EPISODES2D (12) episodes, STEPS (1500) IQL steps, one thread per process.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
STAGE=${1:-all}
WORK=${2:-runs/checkpoints}
EPISODES3D=${EPISODES3D:-44}
EPISODES2D=${EPISODES2D:-12}
STEPS=${STEPS:-1500}
case "$STAGE" in
    collect|datasets|train|ship|all) ;;
    -h|--help) sed -n '2,10p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "train_checkpoints.sh: unknown stage '$STAGE'; choose collect, datasets, train, ship or all." >&2; exit 2 ;;
esac
"$ROOT/scripts/setup.sh"
# shellcheck source=/dev/null
source "$ROOT/scripts/env.sh"
cd "$ROOT"
COLLECT=(--scene two_room --first 0 --epsilon 0.1 --budget 200 --jobs 2 --threads 1 --profile reduced)

collect() {  # episode k runs on training scene k of the family, with seed k
    [ -f "$WORK/bags_skeleton3d/episodes.json" ] ||
        asr_collect --episodes "$EPISODES3D" --output "$WORK/bags_skeleton3d" "${COLLECT[@]}"
    [ -f "$WORK/bags_voronoi2d/episodes.json" ] ||
        asr_collect --episodes "$EPISODES2D" --output "$WORK/bags_voronoi2d" "${COLLECT[@]}" \
            --param skeleton:graph_kind:=voronoi2d
}

datasets() {
    for kind in skeleton3d voronoi2d; do
        [ -f "$WORK/$kind.npz" ] || asr_dataset "$WORK/bags_$kind" --output "$WORK/$kind.npz"
    done
}

train_one() {  # METHOD DATASET FLAGS...
    local method=$1 dataset=$2
    shift 2
    if [ -f "$WORK/$method/model.pt" ]; then
        asr_train "$WORK/$dataset.npz" --output "$WORK/$method" --steps "$STEPS" --threads 1 --resume "$@"
    else
        asr_train "$WORK/$dataset.npz" --output "$WORK/$method" --steps "$STEPS" --threads 1 "$@"
    fi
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

ship() {
    for method in learned learned_no_mmd learned_no_topology learned_no_injection; do
        cp "$WORK/$method/policy.pt" "src/asr_policy/checkpoints/$method.pt"
    done
    ls -l src/asr_policy/checkpoints
}

mkdir -p "$WORK" src/asr_policy/checkpoints
case "$STAGE" in
    collect) collect ;;
    datasets) datasets ;;
    train) train ;;
    ship) ship ;;
    all) collect; datasets; train; ship ;;
esac
