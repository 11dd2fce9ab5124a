#!/usr/bin/env bash
# Installs the Debian 12 packages fbet needs to build, run and test (ROS 1 as Debian packages it).
set -euo pipefail
sudo_cmd=""
[ "$(id -u)" -eq 0 ] || sudo_cmd="sudo"
packages=(
  build-essential cmake catkin python3-catkin-pkg python3-empy
  ros-core rosbash libroscpp-dev python3-rospy python3-roslaunch python3-rostest librostest-dev python3-rosunit
  ros-message-generation ros-message-runtime ros-std-msgs ros-geometry-msgs ros-sensor-msgs ros-visualization-msgs ros-rosgraph-msgs ros-nav-msgs ros-diagnostic-msgs
  python3-genmsg python3-gencpp python3-genpy
  libstd-msgs-dev libstd-srvs-dev libsensor-msgs-dev libgeometry-msgs-dev libvisualization-msgs-dev libnav-msgs-dev
  libdiagnostic-updater-dev libdiagnostic-msgs-dev libnodeletlib-dev libnodeletlib-tools libnodelet-dev pluginlib-dev
  python3-std-msgs python3-std-srvs python3-sensor-msgs python3-geometry-msgs python3-visualization-msgs python3-nav-msgs
  python3-diagnostic-updater python3-diagnostic-msgs python3-actionlib python3-move-base-msgs ros-move-base-msgs
  libtf2-ros-dev libtf2-dev libtf2-sensor-msgs-dev libtf2-eigen-dev python3-tf2-ros libmessage-filters-dev
  libpcl-ros-dev libpcl-conversions-dev libpcl-dev liboctomap-dev libeigen3-dev
  python3-dynamic-reconfigure libdynamic-reconfigure-config-init-mutex-dev
  python3-numpy python3-scipy python3-yaml python3-pil python3-matplotlib python3-pytest python3-psutil
  libdepth-image-proc0d libdepth-image-proc-dev
  libgtest-dev googletest rviz xvfb imagemagick flake8 clang-format
)
if ! dpkg-query -W -f='${Status}\n' "${packages[@]}" 2>/dev/null | grep -qv '^install ok installed$' \
   && [ "$(dpkg-query -W -f='${Status}\n' "${packages[@]}" 2>/dev/null | wc -l)" -eq "${#packages[@]}" ]; then
  exit 0
fi
export DEBIAN_FRONTEND=noninteractive
$sudo_cmd apt-get update -q
$sudo_cmd apt-get install -y -q --no-install-recommends "${packages[@]}"
