#!/usr/bin/python3
"""Reads every JUnit XML file below a folder (gtest, rostest, roslaunch checks, pytest, lint) and
ends with the line 'N passed, N failed, N skipped'.

What counts as a failure, besides a failed or errored test case:
- a suite whose `errors` or `failures` attribute is more than its failed cases show (rosunit
  writes `<testsuite errors="1" tests="0">` when a test's setUpClass raises);
- a suite with no test case at all;
- a file that cannot be read;
- a result file that a registered test should have written and did not (--expect-ctest reads
  them from catkin's CTestTestfile.cmake; --expect names more, as pytest's and lint's).

Counts are of real test cases. A rostest's wrapper case (in rostest-*.xml, one per <test> node:
"the test node started and wrote its results") is not counted as a pass, since its test node's
own cases are in rosunit-*.xml; a wrapper that failed (fixture nodes did not start, no results)
is counted as a failure. Exit 1 on any failure or when no case passed."""
import argparse
import os
import re
import sys
import xml.etree.ElementTree as ET


def why(element, lines=12):
    """The first lines of a failure's message, so that a log that keeps only the end says why."""
    text = (element.get("message") or "") + "\n" + (element.text or "")
    kept = [line for line in text.splitlines() if line.strip()][:lines]
    return "".join("\n    " + line for line in kept)


def suites_of(root):
    if root.tag == "testsuite":
        return [root]
    return list(root.iter("testsuite"))


def declared(suite, name):
    try:
        return int(suite.get(name) or 0)
    except ValueError:
        return 0


def read_file(path):
    """(passed, failed labels, skipped) of one result file."""
    name = os.path.basename(path)
    wrapper = name.startswith("rostest-")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as e:
        return 0, ["%s (unreadable: %s)" % (path, e)], 0
    passed, failed, skipped = 0, [], 0
    suites = suites_of(root)
    if not suites:
        return 0, ["%s: no <testsuite> in it" % path], 0
    for suite in suites:
        cases = suite.findall("testcase")
        bad_cases = 0
        for case in cases:
            label = "%s: %s.%s" % (name, case.get("classname"), case.get("name"))
            bad = case.find("failure")
            bad = case.find("error") if bad is None else bad
            if bad is not None:
                failed.append(label + why(bad))
                bad_cases += 1
            elif case.find("skipped") is not None:
                skipped += 1
            elif not wrapper:
                passed += 1
        unexplained = declared(suite, "errors") + declared(suite, "failures") - bad_cases
        if unexplained > 0:
            err = suite.find("system-err")
            failed.append(
                "%s: suite %s reports %d errors or failures outside its test cases%s"
                % (name, suite.get("name"), unexplained, why(err if err is not None else suite))
            )
        if not cases:
            failed.append("%s: suite %s ran no test case" % (name, suite.get("name")))
    return passed, failed, skipped


def expected_from_ctest(path):
    """The result files of the tests catkin registered (their paths in CTestTestfile.cmake)."""
    with open(path) as f:
        text = f.read()
    build = os.path.dirname(os.path.dirname(os.path.abspath(path)))
    return sorted({os.path.join(build, m) for m in re.findall(r'(test_results/[^" ]+\.xml)', text)})


def main(argv=None):
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("root", help="folder holding the JUnit XML files")
    parser.add_argument(
        "--expect-ctest", help="catkin's CTestTestfile.cmake: each registered test's result file"
    )
    parser.add_argument("--expect", action="append", default=[], help="a result file that must exist")
    args = parser.parse_args(argv)

    passed, failed, skipped = 0, [], 0
    expected = list(args.expect)
    if args.expect_ctest:
        expected += expected_from_ctest(args.expect_ctest)
    for path in expected:
        if not os.path.isfile(path):
            failed.append("%s: missing (the test did not run or wrote no results)" % path)
    for folder, _, files in os.walk(args.root):
        for name in sorted(files):
            if name.endswith(".xml"):
                p, f, s = read_file(os.path.join(folder, name))
                passed, skipped = passed + p, skipped + s
                failed += f
    for label in failed:
        print("FAILED", label)
    print("%d passed, %d failed, %d skipped" % (passed, len(failed), skipped))
    return 1 if failed or passed == 0 else 0


if __name__ == "__main__":
    sys.exit(main())
