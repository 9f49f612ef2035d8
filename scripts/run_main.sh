#!/usr/bin/env bash
# The main job: set up what is missing, then run one closed-loop episode over DDS on the
# default built-in scene (apartment): the simulated Kinect/robot bridge, mapping, skeleton
# graph and the ActiveGS-style policy node, recorded by the episode recorder
# (asr_bringup's explore.launch.yaml). Leaves the bag under bags/, the map (3DGS PLY and voxel
# grid) in <bag>_map/, prints the episode's metrics and writes the PNG report <bag>_report.png.
# Extra arguments go to asr_launch, e.g.
#   profile:=reduced --param sim_bridge:scene:=two_room --param policy:policy:=nearest_frontier
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$ROOT/scripts/setup.sh"
# shellcheck source=/dev/null
source "$ROOT/scripts/env.sh"
cd "$ROOT"
bag="bags/explore_$(date +%Y%m%d_%H%M%S)"
asr_launch asr_bringup explore.launch.yaml --param "episode_recorder:output:=$bag" \
    --param "policy:map_directory:=${bag}_map" "$@"
asr_bag_info "$bag"
# The bridge's parameters given (a mesh file, its up axis, start, bounds) make the same scene to measure against.
bridge=()
args=("$@")
for ((i = 0; i + 1 < ${#args[@]}; i++)); do
  if [[ ${args[i]} == --param && ${args[i + 1]} == sim_bridge:* ]]; then bridge+=(--param "${args[i + 1]}"); fi
done
asr_map_metrics "${bag}_map/map.ply" --bag "$bag" "${bridge[@]}"
asr_episode_report "$bag" "${bridge[@]}"
