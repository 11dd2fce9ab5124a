import importlib.util
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
SHARED = os.path.join(HERE, "..", "..", "..", "..", "shared")

# With the catkin workspace sourced, `fbet` is its devel package (with the generated messages);
# without it, the pure modules still import from src/.
if importlib.util.find_spec("fbet") is None:
    sys.path.insert(0, os.path.join(HERE, "..", "..", "src"))
