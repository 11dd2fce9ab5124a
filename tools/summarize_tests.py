#!/usr/bin/python3
"""Counts the test cases of every JUnit XML file below a folder (gtest, rostest, roslaunch checks,
pytest), lists the failed ones with the start of their messages, and ends with the line 'N passed, N failed'. Exit 1 on a failure or
when nothing ran."""
import os
import sys
import xml.etree.ElementTree as ET


def why(element, lines=12):
    """The first lines of a failure's message, so that a log that keeps only the end says why."""
    text = (element.get("message") or "") + "\n" + (element.text or "")
    kept = [line for line in text.splitlines() if line.strip()][:lines]
    return "".join("\n    " + line for line in kept)


def main(root):
    passed, failed, skipped = 0, [], 0
    for folder, _, files in os.walk(root):
        for name in sorted(files):
            if not name.endswith(".xml"):
                continue
            path = os.path.join(folder, name)
            try:
                cases = ET.parse(path).getroot().iter("testcase")
            except ET.ParseError as e:
                failed.append("%s (unreadable: %s)" % (path, e))
                continue
            for case in cases:
                label = "%s: %s.%s" % (name, case.get("classname"), case.get("name"))
                bad = case.find("failure")
                bad = case.find("error") if bad is None else bad
                if bad is not None:
                    failed.append(label + why(bad))
                elif case.find("skipped") is not None:
                    skipped += 1
                else:
                    passed += 1
    for label in failed:
        print("FAILED", label)
    print("%d passed, %d failed, %d skipped" % (passed, len(failed), skipped))
    return 1 if failed or passed == 0 else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
