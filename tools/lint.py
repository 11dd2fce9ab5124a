#!/usr/bin/python3
"""Lint for the test command: flake8 (fbet/setup.cfg: 110 columns) over the Python sources and
clang-format --dry-run --Werror (fbet/.clang-format) over the C++ sources, one JUnit test case
each in the XML file given, so that the test summary counts them. Exit 1 when either fails.
(black -l 110 formats the Python sources; flake8 is what is checked.)"""
import glob
import os
import subprocess
import sys
from xml.sax.saxutils import escape

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PKG = os.path.join(REPO, "fbet")


def python_files():
    files = glob.glob(os.path.join(PKG, "src", "**", "*.py"), recursive=True)
    files += glob.glob(os.path.join(PKG, "test", "**", "*.py"), recursive=True)
    files += glob.glob(os.path.join(PKG, "scripts", "*")) + glob.glob(os.path.join(PKG, "cfg", "*.cfg"))
    files += glob.glob(os.path.join(REPO, "tools", "*.py")) + [os.path.join(PKG, "setup.py")]
    return sorted(files)


def cpp_files():
    return sorted(
        f
        for pattern in ("src/*.cpp", "include/fbet/*.h", "test/*.cpp", "benchmark/*.cpp")
        for f in glob.glob(os.path.join(PKG, pattern))
    )


def run(name, cmd):
    try:
        result = subprocess.run(cmd, capture_output=True, text=True)
        output, ok = (result.stdout + result.stderr).strip(), result.returncode == 0
    except OSError as e:
        output, ok = "cannot run %s: %s" % (cmd[0], e), False
    if not ok:
        print("lint: %s failed:\n%s" % (name, output), file=sys.stderr)
    return name, ok, output


def main(xml_path):
    cases = [
        run(
            "flake8",
            ["/usr/bin/python3", "-m", "flake8", "--config", os.path.join(PKG, "setup.cfg")] + python_files(),
        ),
        run("clang-format", ["clang-format", "--dry-run", "--Werror", "--style=file"] + cpp_files()),
    ]
    failed = sum(not ok for _, ok, _ in cases)
    with open(xml_path, "w") as f:
        f.write('<?xml version="1.0" encoding="utf-8"?>\n')
        f.write('<testsuite name="lint" tests="%d" failures="%d" errors="0">\n' % (len(cases), failed))
        for name, ok, output in cases:
            f.write('  <testcase classname="lint" name="%s">' % name)
            if not ok:
                f.write('<failure message="%s failed">%s</failure>' % (name, escape(output[:20000])))
            f.write("</testcase>\n")
        f.write("</testsuite>\n")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
