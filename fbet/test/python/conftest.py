import importlib.util
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
# The TUM RGB-D excerpt that ships with the tests (see its SOURCE.txt).
TUM_CABINET = os.path.join(HERE, "..", "data", "tum_fr3_cabinet")

# With the catkin workspace sourced, `fbet` is its devel package (with the generated messages);
# without it (or with only the repository's fbet/ folder on the path, a namespace package), the
# pure modules still import from src/.
_spec = importlib.util.find_spec("fbet")
if _spec is None or _spec.origin is None:
    sys.path.insert(0, os.path.join(HERE, "..", "..", "src"))
