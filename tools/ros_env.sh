# Sourced by the tools: ROS 1 on Debian lives in /usr/bin and its Python modules only in
# /usr/bin/python3, so that python3 must come first on PATH (ahead of pyenv or a venv), for the
# ROS tools that start with "#!/usr/bin/env python3".
export PATH="/usr/bin:$PATH"
hash -r
