#!/usr/bin/env bash
# Installs what fbet needs, builds it, and runs every test: gtest, rostest (the real nodes), the
# launch file checks, the pure-Python tests and lint (flake8, clang-format). Ends with one line
# 'N passed, N failed, N skipped'.
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$repo/tools/ros_env.sh"
bash "$repo/tools/install_deps.sh"
bash "$repo/tools/build.sh"
ws_env
export ROS_HOME="$repo/ws/ros_home" ROS_LOG_DIR="$repo/ws/ros_home/log"
results="$repo/ws/build/test_results"
rm -rf "$results"
cd "$repo/ws"
status=0
# run_tests fails only when a test cannot be built or started; test failures are in the XML files.
catkin_make run_tests -DPYTHON_EXECUTABLE=/usr/bin/python3 -j2 || { echo "catkin run_tests could not run" >&2; status=1; }
# A failed pytest is in its XML; no XML at all fails the summary.
/usr/bin/python3 -m pytest -q "$repo/fbet/test/python" --junitxml="$results/fbet/pytest-python.xml" || true
/usr/bin/python3 "$repo/tools/lint.py" "$results/fbet/lint.xml" || true
/usr/bin/python3 "$repo/tools/summarize_tests.py" "$results" --expect-ctest "$repo/ws/build/fbet/CTestTestfile.cmake" \
  --expect "$results/fbet/pytest-python.xml" --expect "$results/fbet/lint.xml" || status=1
exit $status
