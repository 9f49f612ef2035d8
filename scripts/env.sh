# Source this file (bash) to use the built workspace: the venv, the ROS prefix the
# wheels installed into it, the colcon install space and this project's DDS defaults.
# shellcheck shell=bash
_asr_root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
# shellcheck source=/dev/null
source "$_asr_root/.venv/bin/activate"
export CMAKE_PREFIX_PATH="$_asr_root/.venv${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}"
export AMENT_PREFIX_PATH="$_asr_root/.venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
# colcon's setup scripts reference unset variables; source them without nounset.
_asr_nounset=$(set -o | awk '$1 == "nounset" {print $2}')
set +u
# shellcheck source=/dev/null
source "$_asr_root/install/setup.bash"
[ "$_asr_nounset" = "on" ] && set -u
export RMW_IMPLEMENTATION=${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}
# DDS stays on this machine unless the user widens it (docs/dds.md).
export ROS_AUTOMATIC_DISCOVERY_RANGE=${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}
export PYTHONUNBUFFERED=1
# The native rasteriser (asr_mapping/native) is compiled once per machine into the build folder.
export TORCH_EXTENSIONS_DIR=${TORCH_EXTENSIONS_DIR:-$_asr_root/build/torch_extensions}
unset _asr_root _asr_nounset
# Every package's executables (nodes and tools: asr_launch, asr_bag_repair, ...) on PATH,
# since ros2cli's `ros2 run` is not available from PyPI.
for _asr_bin in "$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"/install/*/lib/*/; do
  case ":$PATH:" in *":${_asr_bin%/}:"*) ;; *) PATH="${_asr_bin%/}:$PATH" ;; esac
done
export PATH
unset _asr_bin
