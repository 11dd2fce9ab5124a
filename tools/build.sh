#!/usr/bin/env bash
# Builds fbet in a catkin workspace at ws/ (Release), on Debian's /usr/bin/python3 whatever
# Python comes first on PATH.
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$repo/tools/ros_env.sh"
mkdir -p "$repo/ws/src"
ln -sfn "$repo/fbet" "$repo/ws/src/fbet"
cd "$repo/ws"
catkin_make -DCMAKE_BUILD_TYPE=Release -DPYTHON_EXECUTABLE=/usr/bin/python3 -DCATKIN_ENABLE_TESTING=ON "$@"
