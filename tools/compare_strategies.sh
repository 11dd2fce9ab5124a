#!/usr/bin/env bash
# Explores each world with each goal-selection strategy (real runs of explore_sim.launch) and prints
# a table of the reports. Usage: tools/compare_strategies.sh [OUTPUT_DIR [WORLD ...]]; the goal
# interfaces to run are FBET_INTERFACES (default "action"; "action topic" runs both).
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$repo/tools/ros_env.sh"
out="${1:-$PWD/fbet_compare}"
shift || true
worlds=("${@:-office meeting_room}")
ws_env
for world in ${worlds[@]}; do
  for strategy in fbet paper nearest gain; do
    for interface in ${FBET_INTERFACES:-action}; do
      dir="$out/${world}_${strategy}_${interface}"
      mkdir -p "$dir"
      roslaunch fbet explore_sim.launch world:="$world" strategy:="$strategy" interface:="$interface" \
        time_limit_s:=300 output_dir:="$dir" > "$dir/roslaunch.log" 2>&1 || true
    done
  done
done
/usr/bin/python3 - "$out" <<'PY'
import glob, json, os, sys
rows = []
for path in sorted(glob.glob(os.path.join(sys.argv[1], "*", "report.json"))):
    r = json.load(open(path))
    t = r["time_to"]
    f = lambda v: "-" if v is None else "%.0f s" % v
    rows.append("| %s | %s | %s | %.1f %% | %s | %s | %s | %.0f m | %d | %d | %d | %s |" % (
        r["world"], r["strategy"], r["interface"], 100 * r["final_coverage"], f(t["90%"]), f(t["95%"]), f(t["99%"]),
        r["path_length_m"], r["goals"], r["goal_switches"], r["collisions"], r["stop_reason"]))
print("| world | strategy | interface | coverage | to 90 % | to 95 % | to 99 % | path | goals | switches > 1 m "
      "| collisions | stopped |")
print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
print("\n".join(rows))
PY
