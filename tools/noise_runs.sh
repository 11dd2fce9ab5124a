#!/usr/bin/env bash
# Explores the built-in worlds with depth noise and with a drifting, noisy pose (real runs of
# explore_sim.launch, lockstep) and prints one line per run. Usage: tools/noise_runs.sh [OUTPUT_DIR [WORLD ...]]
# FBET_SEEDS: the noise seeds (default 0); FBET_NOISE_ARGS: more explore_sim.launch arguments
# (name:=value), e.g. pose_drift_z_m:=0.005 for a pose estimate that drifts in height too.
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$repo/tools/ros_env.sh"
out="${1:-$PWD/fbet_noise}"
shift || true
worlds=("${@:-small_room office meeting_room}")
read -r -a more <<< "${FBET_NOISE_ARGS:-}"
ws_env
for seed in ${FBET_SEEDS:-0}; do
  for world in ${worlds[@]}; do
    for case in depth pose; do
      if [ "$case" = depth ]; then
        extra=(noise_stddev_m:=0.01)
      else
        extra=(pose_drift_m:=0.005 pose_drift_yaw_rad:=0.001 pose_noise_m:=0.01 pose_noise_yaw_rad:=0.005)
      fi
      dir="$out/${world}_$case"
      [ "$seed" = 0 ] || dir="${dir}_s$seed"
      mkdir -p "$dir"
      roslaunch fbet explore_sim.launch world:="$world" time_limit_s:=300 seed:="$seed" output_dir:="$dir" \
        "${extra[@]}" ${more[@]+"${more[@]}"} > "$dir/roslaunch.log" 2>&1 || true
      echo "$world, $case noise, seed $seed: $(sed -n 3,5p "$dir/summary.txt" | tr -s ' ' | tr '\n' ';')"
    done
  done
done
