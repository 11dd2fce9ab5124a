"""tools/summarize_tests.py: a failure anywhere in the results fails the run and is named."""
import importlib.util
import os

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
spec = importlib.util.spec_from_file_location(
    "summarize_tests", os.path.join(HERE, "..", "..", "..", "tools", "summarize_tests.py")
)
summarize = importlib.util.module_from_spec(spec)
spec.loader.exec_module(summarize)

GOOD = """<testsuite name="s" tests="2" errors="0" failures="0">
  <testcase classname="c" name="a"/><testcase classname="c" name="b"/></testsuite>"""
# What rosunit writes when a rostest's setUpClass raises: no case at all.
ERRORED = """<?xml version="1.0" encoding="utf-8"?>
<testsuite errors="1" failures="0" name="unittest.suite.ErrorHolder" tests="0" time="0.0">
  <system-err><![CDATA[AssertionError: the player did not finish]]></system-err></testsuite>"""
WRAPPER = """<testsuite name="rostest" tests="1" errors="0" failures="0">
  <testcase classname="fbet.test_tum" name="testtum_mapping"/></testsuite>"""


def run(tmp_path, files, capsys, argv=()):
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    code = summarize.main([str(tmp_path)] + list(argv))
    return code, capsys.readouterr().out.strip().splitlines()


def test_passing_cases_pass(tmp_path, capsys):
    code, out = run(tmp_path, {"gtest-a.xml": GOOD}, capsys)
    assert code == 0 and out[-1] == "2 passed, 0 failed, 0 skipped"


def test_a_suite_that_errored_before_its_first_case_fails_and_is_named(tmp_path, capsys):
    code, out = run(
        tmp_path, {"rosunit-tum_mapping.xml": ERRORED, "rostest-test_tum_mapping.xml": WRAPPER}, capsys
    )
    assert code == 1
    assert out[-1] == "0 passed, 2 failed, 0 skipped"  # 1 error outside the cases, and no case ran
    assert any("rosunit-tum_mapping.xml" in line and "outside its test cases" in line for line in out)
    assert any("the player did not finish" in line for line in out)


def test_rostest_wrapper_cases_are_not_counted_as_passes(tmp_path, capsys):
    code, out = run(tmp_path, {"rostest-test_x.xml": WRAPPER, "rosunit-x.xml": GOOD}, capsys)
    assert code == 0 and out[-1] == "2 passed, 0 failed, 0 skipped"


def test_failed_cases_and_declared_failures_are_counted_once(tmp_path, capsys):
    text = """<testsuite name="s" tests="2" errors="0" failures="1">
      <testcase classname="c" name="a"><failure message="boom">trace</failure></testcase>
      <testcase classname="c" name="b"/></testsuite>"""
    code, out = run(tmp_path, {"pytest.xml": text}, capsys)
    assert code == 1 and out[-1] == "1 passed, 1 failed, 0 skipped"
    assert "c.a" in out[0] and "boom" in "\n".join(out)


def test_missing_result_files_fail(tmp_path, capsys):
    missing = str(tmp_path / "pytest-python.xml")
    code, out = run(tmp_path, {"gtest-a.xml": GOOD}, capsys, ["--expect", missing])
    assert code == 1 and missing in out[0]


def test_registered_tests_come_from_ctest(tmp_path, capsys):
    build = tmp_path / "build"
    (build / "fbet").mkdir(parents=True)
    (build / "test_results" / "fbet").mkdir(parents=True)
    (build / "fbet" / "CTestTestfile.cmake").write_text(
        'add_test(_ctest_fbet_gtest_a "run_tests.py" "%s/test_results/fbet/gtest-a.xml")\n'
        'add_test(_ctest_fbet_rostest_b "run_tests.py" "%s/test_results/fbet/rostest-test_b.xml")\n'
        % (build, build)
    )
    (build / "test_results" / "fbet" / "gtest-a.xml").write_text(GOOD)
    code = summarize.main(
        [str(build / "test_results"), "--expect-ctest", str(build / "fbet" / "CTestTestfile.cmake")]
    )
    out = capsys.readouterr().out
    assert code == 1 and "rostest-test_b.xml: missing" in out


@pytest.mark.parametrize("text", ["<testsuite", "<testsuite name='s' tests='0'/>"])
def test_unreadable_or_empty_files_fail(tmp_path, capsys, text):
    code, out = run(tmp_path, {"x.xml": text}, capsys)
    assert code == 1
