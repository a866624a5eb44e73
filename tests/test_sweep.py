"""``fabgen sweep``: one row per design, the same on every engine, resumed after kill -9, never stopped by a design."""

from __future__ import annotations

import csv
import io
import os
import shutil
import signal
import subprocess
import sys
import time

import pytest

from conftest import ROOT, TEMPLATES
from optional import need
from fabgen.errors import DesignError
from fabgen.sweep import load_sweep, run_sweep
from fabgen.sweep.rows import TIMING_COLUMNS, read_table

GRID = """fabgen_sweep: 1
base: soft-sixthfinger.yaml
grid:
  module.flexure.length_mm: [11, 13, 15]
  module.tendon.offset_mm: [5, 6, 7]     # 7 leaves no wall outside the channel: refused
"""


@pytest.fixture
def sweep_dir(tmp_path):
    for path in list(TEMPLATES.glob("*.csv")) + [TEMPLATES / "soft-sixthfinger.yaml"]:
        shutil.copy(path, tmp_path / path.name)
    (tmp_path / "grid.yaml").write_text(GRID)
    return tmp_path


def rows_of(path, timing: bool = False) -> list[dict]:
    rows = list(csv.DictReader(io.StringIO(path.read_text())))
    return [{k: v for k, v in r.items() if timing or k not in TIMING_COLUMNS} for r in rows]


def fabgen(*args, **kwargs):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "fabgen", *args], capture_output=True, text=True,
                          env=env, **kwargs)


def test_a_grid_gives_one_row_per_design_and_failures_get_theirs(sweep_dir):
    seen = []
    result = run_sweep(sweep_dir / "grid.yaml", sweep_dir / "out", workers=2,
                       progress=lambda done, total, row: seen.append((done, total, row and row.key)))
    rows = rows_of(result.table)
    assert [s[:2] for s in seen] == [(i, 9) for i in range(10)]  # the bar: once at the start, once a row
    assert sorted(s[2] for s in seen[1:]) == sorted(r["key"] for r in rows)
    assert [(r["module.flexure.length_mm"], r["module.tendon.offset_mm"]) for r in rows] == [
        (l, h) for l in ("11", "13", "15") for h in ("5", "6", "7")]
    assert result.outcomes == {"built": 6, "refused": 3} and (result.ran, result.skipped) == (9, 0)
    for r in rows:
        if r["module.tendon.offset_mm"] == "7":
            assert r["outcome"] == "refused" and r["message"].startswith("module.link.height_mm: ")
            assert r["rms_error_mm"] == ""
        else:
            assert r["outcome"] == "built" and r["message"] == ""
            assert 0 < float(r["rms_error_mm"]) <= float(r["max_error_mm"])
            assert 0 < float(r["infill_min_pct"]) <= float(r["infill_max_pct"]) <= 100
    # the template's row is what `fabgen build` says about it
    template = next(r for r in rows if r["module.flexure.length_mm"] == "13"
                    and r["module.tendon.offset_mm"] == "6")
    from fabgen.pipeline import solve

    _, (solution,) = solve(sweep_dir / "soft-sixthfinger.yaml")
    assert float(template["rms_error_mm"]) == solution.quantised.rms_error_mm
    assert float(template["required_force_n"]) == float(solution.scaling.max_force_n)
    assert not (result.table.parent / "designs").exists()  # parts only with write_parts
    # the tolerance spread is the build's own analysis, as its manifest on disk says
    from fabgen.manifest import read_manifest
    from fabgen.pipeline import build

    built = build(sweep_dir / "soft-sixthfinger.yaml", sweep_dir / "built", report=False)
    spread = read_manifest((built.out_dir / solution.finger.name / "manifest.json").read_bytes()).tolerance
    assert float(template["tolerance_rms_mm"]) == spread.rms_spread_mm > 0
    assert template["tolerance_dominant"] == spread.sources[0].name
    assert all(r["tolerance_rms_mm"] == r["tolerance_dominant"] == "" for r in rows
               if r["outcome"] == "refused")


def test_the_process_pool_and_a_dask_local_cluster_give_the_same_rows(sweep_dir):
    need("distributed")
    pool = run_sweep(sweep_dir / "grid.yaml", sweep_dir / "pool", workers=2)
    dask = run_sweep(sweep_dir / "grid.yaml", sweep_dir / "dask", workers=2, dask="local")
    by_key = [sorted(rows_of(r.table), key=lambda row: row["key"]) for r in (pool, dask)]
    assert by_key[0] == by_key[1] and len(by_key[0]) == 9
    assert rows_of(pool.table) == rows_of(dask.table)  # and in the same, the sweep's, order
    assert all(float(r["build_s"]) > 0 for r in rows_of(dask.table, timing=True))


def test_killed_with_sigkill_and_started_again_it_loses_and_repeats_no_row(sweep_dir):
    table = sweep_dir / "out" / "grid" / "sweep.csv"
    process = subprocess.Popen([sys.executable, "-m", "fabgen", "sweep", str(sweep_dir / "grid.yaml"),
                                "--out", str(sweep_dir / "out"), "--workers", "1"],
                               env=dict(os.environ, PYTHONPATH=str(ROOT)), start_new_session=True,
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and process.poll() is None:
            if table.exists() and table.read_text().count("\n") >= 3:  # the header and two rows
                break
            time.sleep(0.02)
        assert process.poll() is None, "the sweep ended before it could be killed"
    finally:
        os.killpg(process.pid, signal.SIGKILL)  # the sweep and its workers
        process.wait()
    text = table.read_text()
    assert text.endswith("\n")
    before = read_table(text).lines
    assert 2 <= len(before) < 9
    again = fabgen("sweep", str(sweep_dir / "grid.yaml"), "--out", str(sweep_dir / "out"), "-w", "2",
                   timeout=300)
    assert again.returncode == 0, again.stderr
    assert f"({9 - len(before)} run now, {len(before)} already in the table)" in again.stdout
    after = read_table(table.read_text()).lines
    assert len(after) == 9 and table.read_text().count("\n") == 10  # every design once
    assert all(after[key] == line for key, line in before.items())  # the rows of the first run stay
    whole = run_sweep(sweep_dir / "grid.yaml", sweep_dir / "whole", workers=2)
    assert rows_of(table) == rows_of(whole.table)


def test_a_torn_last_line_is_dropped_and_its_design_built_again(sweep_dir):
    first = run_sweep(sweep_dir / "grid.yaml", sweep_dir / "out", workers=2)
    lines = first.table.read_text().splitlines(keepends=True)
    first.table.write_text("".join(lines[:4]) + lines[4][:25])  # header, three rows, part of one
    resumed = run_sweep(sweep_dir / "grid.yaml", sweep_dir / "out", workers=2)
    assert (resumed.ran, resumed.skipped) == (6, 3)
    assert rows_of(resumed.table) == rows_of(sweep_dir / "out" / "grid" / "sweep.csv")
    assert len(read_table(resumed.table.read_text()).lines) == 9


def test_a_table_of_another_sweep_is_not_resumed(sweep_dir):
    run_sweep(sweep_dir / "grid.yaml", sweep_dir / "out", workers=2)
    base = sweep_dir / "soft-sixthfinger.yaml"
    base.write_text(base.read_text().replace("max_force_n: 1.5", "max_force_n: 1.6"))
    with pytest.raises(DesignError, match="holds 9 row\\(s\\) of another sweep"):
        run_sweep(sweep_dir / "grid.yaml", sweep_dir / "out", workers=1)


def test_an_unknown_field_path_is_one_line_naming_it_exit_2(sweep_dir):
    (sweep_dir / "grid.yaml").write_text(GRID.replace("module.tendon.offset_mm", "module.tendon.ofset_mm"))
    done = fabgen("sweep", str(sweep_dir / "grid.yaml"), "--out", str(sweep_dir / "out"))
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr == ("error: grid.module.tendon.ofset_mm: unknown field; expected one of "
                           "offset_mm, diameter_mm, clearance_mm, chamfer_mm\n")
    assert not (sweep_dir / "out").exists()


@pytest.mark.parametrize("path, message", [
    ("modul.flexure.length_mm", "grid.modul.flexure.length_mm: modul: unknown field; expected one of "
                                "fabgen, name, checks, printer, module, material, assembly, fingers, simulation, tolerances, loads"),
    ("fingers[3].routing", "grid.fingers[3].routing: the base design has no fingers[3] (it lists 1)"),
    ("fingers[0].modules[2].link.length_mm", "grid.fingers[0].modules[2].link.length_mm: "
     "fingers[0].modules is not a list in the base design (it is int), so it has no item [2]"),
    ("module.flexure.length_mm.x", "grid.module.flexure.length_mm.x: module.flexure.length_mm is not "
                                   "a mapping in the base design"),
    ("module..length_mm", "grid.module..length_mm: not a field path (names joined by '.', list items "
                          "as [0] or [*])"),
])
def test_paths_that_lead_nowhere_are_refused_before_anything_is_built(sweep_dir, path, message):
    (sweep_dir / "grid.yaml").write_text(GRID.replace("module.tendon.offset_mm", path))
    with pytest.raises(DesignError) as error:
        load_sweep(sweep_dir / "grid.yaml")
    assert str(error.value) == message


def test_a_list_of_designs_with_tables_targets_and_every_finger(sweep_dir):
    (sweep_dir / "list.yaml").write_text("""fabgen_sweep: 1
name: by-list
base: soft-sixthfinger.yaml
list:
  - material.flexure: tpu-table1
  - fingers[*].target.joint_trajectory: second-synergy.csv
  - module.flexure.length_mm: 3         # the links would collide: the statics refuse it
  - material.flexure: missing.csv
""")
    result = run_sweep(sweep_dir / "list.yaml", sweep_dir / "out", workers=2, write_parts=True)
    rows = rows_of(result.table)
    assert [r["outcome"] for r in rows] == ["built", "built", "refused", "refused"]
    assert rows[2]["message"].endswith("the equilibrium would bend the joint past 0.375 rad, where its "
                                       "links touch")  # issue 11: never a pose past the contact
    assert rows[3]["message"].startswith("material.flexure: file not found: ")
    assert rows[0]["fingers[*].target.joint_trajectory"] == "" and rows[1]["material.flexure"] == ""
    designs = result.table.parent / "designs"
    assert sorted(p.name for p in designs.iterdir()) == sorted(r["key"] for r in rows[:2])
    built = designs / rows[1]["key"] / "soft-sixthfinger"
    assert (built / "sixth" / "manifest.json").is_file() and (built / "soft-sixthfinger.xml").is_file()
    assert b"second-synergy.csv" in (built / "sixth" / "manifest.json").read_bytes()


def test_a_worker_that_dies_costs_only_its_own_design():
    from fabgen.sweep import engines
    from fabgen.sweep.task import Task
    from sweep_helpers import dies_on_key_c

    tasks = [Task("base.yaml", key, ()) for key in "abcde"]
    rows = list(engines.run(engines.process_pool(2), tasks, 4, new_pool=lambda: engines.process_pool(2),
                            function=dies_on_key_c))
    by_key = {r.key: r for r in rows}
    assert sorted(by_key) == list("abcde") and len(rows) == 5
    assert by_key["c"].outcome == "error" and "BrokenProcessPool" in by_key["c"].message
    assert all(by_key[k].outcome == "built" for k in "abde")


@pytest.mark.parametrize("text, message", [
    ("fabgen_sweep: 2\nbase: soft-sixthfinger.yaml\ngrid: {a: [1]}\n",
     "fabgen_sweep: must be 1 (the sweep file format version), got 2"),
    ("fabgen_sweep: 1\nbase: soft-sixthfinger.yaml\n", "grid.yaml: must give exactly one of grid or list"),
    ("fabgen_sweep: 1\nbase: soft-sixthfinger.yaml\ngrid: {module.flexure.length_mm: []}\n",
     "grid.module.flexure.length_mm: must be a non-empty list of values, got a list of 0"),
    ("fabgen_sweep: 1\nbase: soft-sixthfinger.yaml\ngrid: {module.flexure.length_mm: [11, 11]}\n",
     "grid: design 2 repeats an earlier one (the same overrides)"),
    ("fabgen_sweep: 1\nbase: soft-sixthfinger.yaml\ngrid:\n" + "".join(
        f"  module.flexure.{k}: [{', '.join(str(v) for v in range(1, 41))}]\n"
        for k in ("length_mm", "thickness_mm", "width_mm", "tab_mm")),
     "grid: makes 2560000 designs, more than the 1000000 a sweep may have"),
    ("fabgen_sweep: 1\nbase: nothing.yaml\ngrid: {module.flexure.length_mm: [11]}\n",
     "base: file not found: "),
])
def test_bad_sweep_files_end_in_one_line(sweep_dir, text, message):
    (sweep_dir / "grid.yaml").write_text(text)
    with pytest.raises(DesignError) as error:
        load_sweep(sweep_dir / "grid.yaml")
    assert str(error.value).startswith(message)
