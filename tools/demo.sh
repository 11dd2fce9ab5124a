#!/usr/bin/env bash
# Installs what fbet needs, builds it, and runs the main job on the built-in default: the simulated
# MAV explores the office world with fbet (fbet_server, fbet_frontier) until exploration is complete
# or 300 s of simulated time pass; the report goes to ./fbet_output (or OUTPUT_DIR). Extra arguments
# go to roslaunch (e.g. world:=meeting_room strategy:=nearest rviz:=true).
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$repo/tools/ros_env.sh"
output="${OUTPUT_DIR:-$PWD/fbet_output}"
bash "$repo/tools/install_deps.sh"
mkdir -p "$repo/ws"
bash "$repo/tools/build.sh" > "$repo/ws/build.log" 2>&1 || { tail -n 40 "$repo/ws/build.log"; exit 1; }
ws_env
summary="$output/summary.txt"
rm -f "$summary"
# sim_mav writes the summary and ends; the rest of the launch is then shut down as Ctrl-C would,
# so that the demo ends with the summary and exit code 0 (a required node's end is an alarm in red).
roslaunch fbet explore_sim.launch world:=office time_limit_s:=300 output_dir:="$output" end_launch:=false "$@" &
launch=$!
trap 'kill -INT "$launch" 2>/dev/null || true' INT TERM
while kill -0 "$launch" 2>/dev/null && [ ! -s "$summary" ]; do sleep 1; done
sleep 3  # sim_mav prints the summary after writing it
kill -INT "$launch" 2>/dev/null || true
wait "$launch" || true
[ -s "$summary" ] || { echo "the run ended without a summary: see the log above" >&2; exit 1; }
echo "fbet demo done: $summary"
