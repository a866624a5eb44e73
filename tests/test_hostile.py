"""Hostile design inputs: each refused at load in one line, exit 2, in bounded memory and time.

Every case of :mod:`hostile` runs as a real ``fabgen build`` in a child process whose
address space is capped at 300 MB, with a hang guard; nothing may be written.
bench/bench_hostile.py times the same cases.
"""

import subprocess

import pytest

from hostile import CASES, HANG_SECONDS, run


@pytest.mark.parametrize("case", list(CASES))
def test_hostile_input_is_refused_in_one_line(tmp_path, case):
    make, message = CASES[case]
    design = make(tmp_path)
    try:
        done = run(design, tmp_path)
    except subprocess.TimeoutExpired:
        pytest.fail(f"{case}: no answer within {HANG_SECONDS} s")
    output = done.stdout + done.stderr
    assert done.returncode == 2, output[-2000:]
    assert "Traceback" not in output and "MemoryError" not in output
    assert done.stdout == "" and output.count("\n") == 1 and output.startswith("error: "), output[:2000]
    assert message in output, output
    assert len(output) < 400  # a bad value is quoted, never dumped
    assert not (tmp_path / "out").exists()
