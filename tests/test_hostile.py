"""The whole corpus of bad input, each case as a real fabgen process under a memory cap (issue 14 §1, §2).

- :data:`hostile.CASES`, design inputs: ``fabgen build`` refuses each at load in one
  line, exit 2, nothing written;
- :data:`hostile.VALIDATE_CASES`, tampered build folders (a zip bomb, files too large,
  FIFOs, links out of the folder, paths up the tree, ...), and every committed case of
  tests/data/broken/, and folders whose files sit at validate's caps
  (:data:`hostile.AT_CAPS`): ``fabgen validate`` answers with exit 2 and one line for a folder
  it cannot read, or its FAIL lines and exit 1; warnings only as ``warning:`` lines.

No answer holds a traceback. Each child's address space is capped at 300 MB (200 MB
for the zip bombs), with a hang guard. bench/bench_hostile.py times the same cases.
"""

import json
import re
import shutil
import subprocess

import pytest

from hostile import AT_CAPS, CASES, HANG_SECONDS, VALIDATE_CASES, good_build, run, run_validate

from conftest import ROOT

BROKEN = ROOT / "tests" / "data" / "broken"
BROKEN_CASES = sorted(p.name for p in BROKEN.iterdir() if p.is_dir())


def check_answer(done: subprocess.CompletedProcess, code: int, message: str) -> None:
    """One answer's shape: the exit code, one line (exit 2) or only FAIL lines, and no traceback."""
    output = done.stdout + done.stderr
    assert done.returncode == code, output[-2000:]
    assert "Traceback" not in output and "MemoryError" not in output, output[-2000:]
    assert all(line.startswith("warning: ") for line in done.stderr.splitlines() if code != 2), done.stderr
    if code == 2:
        assert done.stdout == "" and done.stderr.count("\n") == 1, output[:2000]
        assert done.stderr.startswith("error: ") and message in done.stderr, output
        assert len(done.stderr) < 600  # a bad value is quoted, never dumped
        return
    lines = done.stdout.splitlines()
    summary = re.fullmatch(r"\d+ checks, (\d+) failed", lines[-1] if lines else "")
    assert summary, done.stdout[-2000:]
    assert all(line.startswith("FAIL ") for line in lines[:-1]), done.stdout[:2000]
    assert len(lines) - 1 == int(summary[1]) and (code == 1) == (int(summary[1]) > 0)
    assert message in output, output[:2000]


@pytest.mark.parametrize("case", list(CASES))
def test_hostile_input_is_refused_in_one_line(tmp_path, case):
    make, message = CASES[case]
    design = make(tmp_path)
    try:
        done = run(design, tmp_path)
    except subprocess.TimeoutExpired:
        pytest.fail(f"{case}: no answer within {HANG_SECONDS} s")
    check_answer(done, 2, message)
    assert len(done.stderr) < 400
    assert not (tmp_path / "out").exists()


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    return good_build(tmp_path_factory.mktemp("good"))


@pytest.mark.parametrize("case", list(VALIDATE_CASES) + list(AT_CAPS))
def test_a_tampered_build_folder_gets_one_line_or_its_fail_lines(good, tmp_path, case):
    make, arguments, code, message, memory = {**VALIDATE_CASES, **AT_CAPS}[case]
    folder = make(tmp_path, good)
    try:
        done = run_validate(folder, arguments, memory)
    except subprocess.TimeoutExpired:
        pytest.fail(f"{case}: no answer within {HANG_SECONDS} s")
    check_answer(done, code, message)
    assert done.peak_rss_bytes < memory, f"{case}: peak {done.peak_rss_bytes / 2**20:.0f} MiB"


@pytest.mark.parametrize("case", BROKEN_CASES)
def test_every_broken_output_gets_one_line_or_its_fail_lines(good, tmp_path, case):
    expect = json.loads((BROKEN / case / "expect.json").read_text())
    folder = tmp_path / "design"
    shutil.copytree(good, folder)
    for path in (BROKEN / case).rglob("*"):
        if path.is_file() and path.name != "expect.json":
            (folder / path.relative_to(BROKEN / case)).write_bytes(path.read_bytes())
    for name in expect.get("remove", []):
        (folder / name).unlink()
    check_answer(run_validate(folder), expect["exit"], expect.get("warning", expect["message"]))
    if "strict_exit" in expect:
        check_answer(run_validate(folder, ("--strict",)), expect["strict_exit"], "files.unlisted")
