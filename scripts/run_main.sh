#!/usr/bin/env bash
# The main job: set up what is missing, then start the simulated Kinect/robot bridge on
# the default built-in scene with the mapping node and the episode recorder, drive a
# scripted tour through every room, and leave the bag under bags/ with the map (3DGS
# PLY and voxel grid) beside it in <bag>_map/. Extra arguments go to asr_launch, e.g.
#   --param sim_bridge:scene:=two_storey --param scripted_tour:scene:=two_storey
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$ROOT/scripts/setup.sh"
# shellcheck source=/dev/null
source "$ROOT/scripts/env.sh"
cd "$ROOT"
bag="bags/tour_$(date +%Y%m%d_%H%M%S)"
asr_launch asr_sim_bridge tour.yaml --param "episode_recorder:output:=$bag" \
    --param "scripted_tour:map_directory:=${bag}_map" "$@"
asr_bag_info "$bag"
asr_map_metrics "${bag}_map/map.ply" --bag "$bag"
