# Sourced by the tools: ROS 1 on Debian lives in /usr/bin and its Python modules only in
# /usr/bin/python3, so that python3 must come first on PATH (ahead of pyenv or a venv), for the
# ROS tools that start with "#!/usr/bin/env python3".
export PATH="/usr/bin:$PATH"
hash -r

# The built workspace (ws/), for the tools that run fbet: catkin's setup reads unset variables.
fbet_tools="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ws_env() {
  set +u
  source "$fbet_tools/../ws/devel/setup.bash"
  set -u
}
