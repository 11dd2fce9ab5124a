"""docs/README.md links every page and picture under docs/, and docs/experiments/README.md every
file of the experiments: a page nobody can find is a page nobody reads."""
import os

import pytest

DOCS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "..", "docs")


@pytest.mark.skipif(not os.path.isdir(DOCS), reason="the package alone, without the repository's docs/")
@pytest.mark.parametrize("folder", [".", "experiments"])
def test_every_file_is_in_its_index(folder):
    path = os.path.join(DOCS, folder)
    with open(os.path.join(path, "README.md")) as f:
        index = f.read()
    files = [n for n in os.listdir(path) if os.path.isfile(os.path.join(path, n)) and n != "README.md"]
    assert files
    missing = [n for n in files if "(%s)" % n not in index]
    assert missing == []
