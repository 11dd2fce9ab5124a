#!/usr/bin/env bash
# Installs what fbet needs, builds it, and runs the main job on the built-in default: the simulated
# RGB-D camera flies its scripted path through the office world while fbet_server maps it; the map
# and a summary go to ./fbet_output (or OUTPUT_DIR). Extra arguments go to roslaunch.
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$repo/tools/ros_env.sh"
output="${OUTPUT_DIR:-$PWD/fbet_output}"
bash "$repo/tools/install_deps.sh"
mkdir -p "$repo/ws"
bash "$repo/tools/build.sh" > "$repo/ws/build.log" 2>&1 || { tail -n 40 "$repo/ws/build.log"; exit 1; }
set +u
source "$repo/ws/devel/setup.bash"
set -u
exec roslaunch fbet sim_mapping.launch output_dir:="$output" "$@"
