#!/usr/bin/env bash
# The main job: set up what is missing, then run the node set on the default scene and
# leave a bag under bags/. Until the simulated bridge exists the "scene" is the demo
# publisher's synthetic RGB-D stream (README, "Main job"). Extra arguments go to asr_launch,
# e.g. --param demo_publisher:frames:=300
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$ROOT/scripts/setup.sh"
# shellcheck source=/dev/null
source "$ROOT/scripts/env.sh"
cd "$ROOT"
bag="bags/demo_$(date +%Y%m%d_%H%M%S)"
asr_launch asr_sim_bridge demo.yaml --param "episode_recorder:output:=$bag" "$@"
asr_bag_info "$bag"
