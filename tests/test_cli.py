"""The fabgen command: through typer's CliRunner and as a real subprocess with pipes."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

import fabgen.cli as cli
import fabgen.pipeline as pipeline
from fabgen.cli import app

from conftest import ROOT, SECOND, SIXTH

runner = CliRunner()
COMMANDS = ("build", "solve", "report", "validate")
#: long enough that rich, wrapping at 80 columns, would split them
LONG_FINGER = "a-finger-whose-name-is-long-enough-to-wrap-any-table"
LONG_DESIGN = "a-design-whose-name-is-also-long-enough-to-wrap"


def snapshot(folder: Path) -> dict:
    return {p.relative_to(folder): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def fabgen(*args, cwd=None, columns="80", python_options=()):
    """``python -m fabgen ...`` with stdout and stderr on pipes."""
    env = {**os.environ, "PYTHONPATH": str(ROOT), "COLUMNS": columns}
    return subprocess.run([sys.executable, *python_options, "-m", "fabgen", *args],
                          capture_output=True, text=True, cwd=cwd, env=env, timeout=300)


def plain(text: str) -> str:
    """``text`` without its terminal colour codes."""
    return re.sub(r"\x1b\[[0-9;?]*[A-Za-z]", "", text)


def drop_last_facet(stl: Path) -> None:
    """Make a binary STL open: one facet fewer (mesh.closed then fails)."""
    data = bytearray(stl.read_bytes())
    count = int.from_bytes(data[80:84], "little")
    data[80:84] = (count - 1).to_bytes(4, "little")
    stl.write_bytes(bytes(data[:-50]))


@pytest.fixture(scope="module")
def long_names(tmp_path_factory):
    """A build of the template under long names, one of its links made open."""
    folder = tmp_path_factory.mktemp("long")
    for csv in (ROOT / "templates").glob("*.csv"):
        (folder / csv.name).write_bytes(csv.read_bytes())
    text = SIXTH.read_text().replace("name: soft-sixthfinger", f"name: {LONG_DESIGN}")
    design = folder / "design.yaml"
    design.write_text(text.replace("name: sixth", f"name: {LONG_FINGER}"))
    built = fabgen("build", str(design), "-o", str(folder / "out"), columns="40")
    assert built.returncode == 0, built.stderr
    out = folder / "out" / LONG_DESIGN
    drop_last_facet(out / LONG_FINGER / "parts" / "link-03-straight.stl")
    return design, out, built


def test_build_summary_lines_never_wrap_in_a_pipe(long_names):
    _, out, built = long_names
    lines = built.stdout.splitlines()
    assert lines[0].startswith(f"{LONG_FINGER}: 7 joints, tendon force ")
    assert lines[0].endswith(" mm after quantisation")
    assert lines[1].startswith(f"{LONG_FINGER}: fingertip error RMS/max continuous ")
    assert lines[2].startswith(f"{LONG_FINGER}: weighs ") and " grasp at sample 20 " in lines[2]
    assert lines[3] == f"wrote 54 files to {out}"
    assert len(lines) == 4  # no progress display in a pipe
    assert built.stderr.startswith(f"warning: {LONG_FINGER}: ") or built.stderr == ""


def test_solve_summary_lines_never_wrap_in_a_pipe(long_names):
    design, _, _ = long_names
    done = fabgen("solve", str(design), columns="40")
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert lines[0] == (f"{LONG_DESIGN} / {LONG_FINGER}: exact tendon, tpu-table1, pchip "
                        "(k in N·mm/rad)")
    summary = [line for line in lines if line.startswith("joint-trajectory: tendon force")]
    assert len(summary) == 1 and summary[0].endswith(" mm)")
    rows = [line.split() for line in lines if line.split()[:1] and line.split()[0] in "1234567"]
    assert [r[0] for r in rows] == list("1234567") and all(len(r) == 10 for r in rows)


FAIL_LINE = re.compile(rf"FAIL {LONG_FINGER}/(\S+) (\S+): (.+) \(required (.+)\)")
OK_LINE = re.compile(rf"ok {LONG_FINGER}/(\S+) (\S+): (.+)")


def check_validate_lines(stdout: str, verbose: bool) -> None:
    lines = stdout.splitlines()
    fails = [FAIL_LINE.fullmatch(line) for line in lines if line.startswith("FAIL")]
    oks = [OK_LINE.fullmatch(line) for line in lines if line.startswith("ok ")]
    assert fails and all(fails), lines[:5]
    assert ("link-03-straight", "mesh.closed") in {(m[1], m[2]) for m in fails}
    assert lines[: len(fails)] == [m[0] for m in fails]  # failures first
    total, failed = map(int, re.fullmatch(r"(\d+) checks, (\d+) failed", lines[-1]).groups())
    assert failed == len(fails)
    assert len(oks) == (total - failed if verbose else 0) and all(oks)
    assert len(lines) == len(fails) + len(oks) + 1  # nothing else, nothing wrapped


@pytest.mark.parametrize("verbose", [False, True])
def test_validate_in_a_pipe_prints_one_line_per_failed_check(long_names, verbose):
    _, out, _ = long_names
    done = fabgen("validate", str(out), *(["--verbose"] if verbose else []), columns="40")
    assert done.returncode == 1 and done.stderr == ""
    check_validate_lines(done.stdout, verbose)


@pytest.mark.parametrize("verbose", [False, True])
def test_validate_through_clirunner_prints_the_same_lines(long_names, verbose):
    _, out, _ = long_names
    result = runner.invoke(app, ["validate", str(out)] + (["-v"] if verbose else []),
                           env={"COLUMNS": "40"})
    assert result.exit_code == 1
    check_validate_lines(result.stdout, verbose)


def test_validate_in_a_terminal_shows_a_table_that_never_folds_names(long_names, monkeypatch):
    _, out, _ = long_names
    monkeypatch.setattr(cli, "_is_terminal", lambda stream: True)
    wide = runner.invoke(app, ["validate", str(out)], env={"COLUMNS": "200"})
    assert wide.exit_code == 1
    lines = plain(wide.stdout).splitlines()
    assert lines[0].split() == ["finger", "item", "check", "measured", "required"]
    rows = [line.split() for line in lines if LONG_FINGER in line]
    assert rows and all(r[1] == LONG_FINGER and r[0] in ("ok", "FAIL") for r in rows)
    assert ["FAIL", LONG_FINGER, "link-03-straight", "mesh.closed"] == rows[0][:4]
    total = int(lines[-1].split()[0])
    assert len(rows) == total  # every check's row holds the whole finger name, none is folded
    items = {r[2] for r in rows}
    assert "link-03-straight" in items and all(re.fullmatch(r"(link|flexure|joint)-\d\d(-\w+)?|"
                                                            r"fit-coupon(-pocket|-tab)?|.+\.(3mf|xml)", item)
                                                for item in items)
    quiet = runner.invoke(app, ["validate", str(out), "-q"], env={"COLUMNS": "200"})
    assert {line.split()[0] for line in plain(quiet.stdout).splitlines() if LONG_FINGER in line} == {"FAIL"}
    # too narrow for the table: the plain lines, still whole
    narrow = runner.invoke(app, ["validate", str(out)], env={"COLUMNS": "60"})
    assert plain(narrow.stdout).splitlines()[0].startswith(f"FAIL {LONG_FINGER}/")


def test_build_through_clirunner(tmp_path):
    result = runner.invoke(app, ["build", str(SECOND), "--out", str(tmp_path), "--quiet"])
    assert result.exit_code == 0, result.output
    assert "wrote 54 files" in result.output
    assert (tmp_path / "second-synergy" / "sixth" / "parts" / "link-01-crossing.stl").is_file()


def test_solve_prints_the_joint_table():
    result = runner.invoke(app, ["solve", str(SIXTH)])
    assert result.exit_code == 0, result.output
    lines = [line.split() for line in result.output.splitlines()]
    rows = [cells for cells in lines if cells and cells[0] in "1234567" and len(cells) == 10]
    assert [r[0] for r in rows] == list("1234567")
    assert [r[1] for r in rows] == ["straight"] * 7
    assert float(rows[-1][2]) == pytest.approx(46.052, abs=1e-3)
    assert rows[-1][6] == "100"  # plain rounding; the printed lattice point is beside it
    assert [r[5] for r in rows] == ["38", "46", "51", "55", "59", "65", "99"]


BAD_DESIGNS = {
    "negative thickness": ({"thickness_mm: 2.5": "thickness_mm: -2"},
                           "module.flexure.thickness_mm: must be from 0.01 to 500 mm, got -2"),
    "unknown routing": ({"routing: auto": "routing: [auto, auto, sideways, auto, auto, auto, auto]"},
                        "fingers[0].routing[2]: must be one of auto, straight, switched"),
    "wrong trajectory columns": ({"modules: 7": "modules: 5"},
                                 "fingers[0].target.joint_trajectory: first-synergy.csv line 3"),
    "stiffness span beyond the material": (
        {"infill_step_pct: 1": "infill_step_pct: 1\n", "flexure: tpu-table1": "flexure: narrow.csv"},
        "fingers[0]: stiffness ratios span"),
}


@pytest.mark.parametrize("case", list(BAD_DESIGNS))
def test_bad_design_exits_2_names_the_field_and_writes_nothing(design_copy, tmp_path, case):
    replace, message = BAD_DESIGNS[case]
    (tmp_path / "narrow.csv").write_text(
        "# geometry: length_mm=13 thickness_mm=2.5 width_mm=21\n"
        "infill_pct,young_modulus_mpa,stiffness_nmm_per_rad,lateral_stiffness_nmm_per_rad,"
        "torsional_stiffness_nmm_per_rad\n10,1,20,300,20\n100,2,46,600,40\n")
    path = design_copy(SIXTH, replace)
    out = tmp_path / "out"
    runner.invoke(app, ["build", str(SIXTH), "--out", str(out), "--quiet"])
    before = snapshot(out)
    result = runner.invoke(app, ["build", str(path), "--out", str(out), "--quiet"])
    assert result.exit_code == 2
    assert message in result.output
    assert "Traceback" not in result.output
    assert len([line for line in result.output.splitlines() if line.strip()]) == 1
    assert snapshot(out) == before


@pytest.mark.parametrize("command", ["build", "solve"])
def test_an_error_is_exactly_one_line_with_nothing_before_it(design_copy, tmp_path, command):
    path = design_copy(SIXTH, {"thickness_mm: 2.5": "thickness_mm: -2"})
    args = [command, str(path)] + (["-o", str(tmp_path / "out")] if command == "build" else [])
    done = fabgen(*args, columns="200")
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr == "error: module.flexure.thickness_mm: must be from 0.01 to 500 mm, got -2\n"
    assert not (tmp_path / "out").exists()


def test_unreadable_inputs_exit_2_in_every_command(tmp_path):
    (tmp_path / "folder.yaml").mkdir()
    for args in (["build", str(tmp_path / "folder.yaml"), "-o", str(tmp_path / "out")],
                 ["solve", str(tmp_path / "folder.yaml")], ["solve", str(tmp_path / "nope.yaml")],
                 ["validate", str(tmp_path / "nope")], ["report", str(tmp_path / "nope")]):
        result = runner.invoke(app, args)
        assert result.exit_code == 2, (args, result.output)
        assert result.output.startswith("error: ") and result.output.count("\n") == 1, result.output
    assert not (tmp_path / "out").exists()


def disk_full(*args, **kwargs):
    raise OSError(28, "No space left on device")


@pytest.mark.parametrize("command", COMMANDS)
def test_oserror_exits_1_in_every_command(command, monkeypatch, tmp_path):
    monkeypatch.setattr(pipeline, command, disk_full)
    result = runner.invoke(app, [command, str(tmp_path)])
    assert result.exit_code == 1
    assert result.output == "error: [Errno 28] No space left on device\n"


def test_real_oserrors_while_writing_exit_1(tmp_path):
    (tmp_path / "a-file").write_text("")
    build = fabgen("build", str(SIXTH), "-o", str(tmp_path / "a-file" / "out"), "-q")
    assert build.returncode == 1 and build.stdout == ""
    assert build.stderr.startswith("error: [Errno 20] Not a directory") and build.stderr.count("\n") == 1
    good = tmp_path / "good"
    assert runner.invoke(app, ["build", str(SIXTH), "-o", str(good), "-q"]).exit_code == 0
    result = runner.invoke(app, ["validate", str(good / "soft-sixthfinger"), "--json",
                                 str(tmp_path / "a-file" / "report.json")])
    assert result.exit_code == 1
    assert result.output.splitlines()[-1].startswith("error: [Errno 20] Not a directory")


def test_version_and_help():
    from fabgen import __version__
    assert runner.invoke(app, ["--version"]).output.strip() == f"fabgen {__version__}"
    help_text = runner.invoke(app, ["--help"]).output
    for command in COMMANDS:
        assert command in help_text


FLAGS = {"build": ("--quiet", "--report", "--no-report"), "validate": ("--quiet", "--verbose"),
         "solve": (), "report": (), "": ("--version",)}


@pytest.mark.parametrize("rich", ["1", "0"], ids=["rich", "plain"])
def test_boolean_flags_show_no_metavar_in_help(rich):
    env = {**os.environ, "PYTHONPATH": str(ROOT), "TYPER_USE_RICH": rich, "COLUMNS": "120"}
    for command, flags in FLAGS.items():
        args = [command, "--help"] if command else ["--help"]
        done = subprocess.run([sys.executable, "-m", "fabgen", *args], capture_output=True,
                              text=True, env=env, timeout=60)
        assert done.returncode == 0, done.stderr
        text = done.stdout
        for flag in flags:
            line = next(line for line in text.splitlines() if flag in line)
            assert not re.search(r"<bool>|BOOLEAN|\bbool\b", line, re.I), line
        assert not re.search(r"<bool>|BOOLEAN", text, re.I), text


def screen(output: bytes) -> list[str]:
    """The lines a terminal shows after ``output``: enough of one for rich's progress display
    (carriage return, newline, cursor up, erase line; colours and cursor hiding ignored)."""
    lines, row, col = [""], 0, 0
    for token in re.findall(rb"\x1b\[[0-9;?]*[A-Za-z]|\r|\n|[^\x1b\r\n]+", output):
        if token == b"\r":
            col = 0
        elif token == b"\n":
            row, col = row + 1, 0
            lines += [""] * (row + 1 - len(lines))
        elif token.startswith(b"\x1b["):
            if token.endswith(b"A"):
                row = max(0, row - int(token[2:-1] or 1))
            elif token == b"\x1b[2K":
                lines[row] = ""
        else:
            text = token.decode()
            lines[row] = lines[row][:col].ljust(col) + text + lines[row][col + len(text):]
            col += len(text)
    while lines and not lines[-1].strip():
        lines.pop()
    return [line.rstrip() for line in lines]


def test_in_a_terminal_the_progress_display_leaves_no_line_before_an_error(design_copy):
    import pty

    path = design_copy(SIXTH, {"thickness_mm: 2.5": "thickness_mm: -2"})
    leader, follower = pty.openpty()
    env = {**os.environ, "PYTHONPATH": str(ROOT), "COLUMNS": "100", "TERM": "xterm"}
    process = subprocess.Popen([sys.executable, "-m", "fabgen", "build", str(path), "-o",
                                str(path.parent / "out")], stdout=follower, stderr=follower, env=env)
    os.close(follower)
    output = b""
    while True:
        try:
            chunk = os.read(leader, 65536)
        except OSError:  # the child closed the terminal
            break
        if not chunk:
            break
        output += chunk
    os.close(leader)
    assert process.wait(timeout=120) == 2
    assert b"loading design" in output  # the progress display did show
    assert screen(output) == [
        "error: module.flexure.thickness_mm: must be from 0.01 to 500 mm, got -2"]
