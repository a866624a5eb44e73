"""A design's fingers and their checks shared between processes (``fabgen build --jobs``): the same
files and check rows, the same errors, the caller's warning filters (:mod:`fabgen.pipeline.parallel`)."""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
import types
import warnings
from pathlib import Path

import numpy as np
import pytest

from fabgen.errors import DesignError, SolveError
from fabgen.pipeline import build
from fabgen.pipeline.parallel import Workers, available_cpus, worker_count, workers

ROOT = Path(__file__).resolve().parent.parent


def _joints(path: Path, ratios) -> Path:
    """A joint trajectory a constant stiffness makes (linear tendon model), stiffness ``ratios``."""
    force = np.linspace(0.0, 1.0, 11)
    q = force[:, None] * 6.0 / np.asarray(ratios, dtype=float)[None, :]
    q *= 1.0 / q[-1].sum()
    path.write_text("".join(",".join(f"{v:.9g}" for v in (f, *row)) + "\n" for f, row in zip(force, q)))
    return path


def _design(folder: Path, name: str, fingers: list[tuple[str, list[float]]]) -> Path:
    rows = []
    for finger, ratios in fingers:
        csv = _joints(folder / f"{finger}.csv", ratios)
        rows.append(f"  - {{name: {finger}, modules: {len(ratios)}, tendon_model: linear, "
                    f"target: {{joint_trajectory: {csv.name}}}}}")
    path = folder / f"{name}.yaml"
    path.write_text(f"fabgen: 1\nname: {name}\nfingers:\n" + "\n".join(rows) + "\n")
    return path


def _tree(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_the_worker_count_is_the_jobs_asked_or_the_cpus_and_never_more_than_the_fingers():
    assert worker_count(1, 5) == 1 and worker_count(3, 5) == 3 and worker_count(8, 2) == 2
    assert worker_count(0, 64) == min(available_cpus(), 64) >= 1 and worker_count(0, 1) == 1
    for bad in (-1, 1.5, True, "2"):
        with pytest.raises(ValueError, match="jobs must be a whole number"):
            worker_count(bad, 3)


def test_field_errors_and_read_only_mappings_cross_a_process_boundary_whole():
    for error in (DesignError("fingers[1].modules", "must be at least 2"),
                  SolveError("", "ratios outside the material", joint=3)):
        back = pickle.loads(pickle.dumps(error))
        assert type(back) is type(error) and str(back) == str(error)
        assert (back.field, back.reason, back.joint) == (error.field, error.reason, error.joint)
    proxy = types.MappingProxyType({"prusaslicer": types.MappingProxyType({"fill_density": "20%"})})
    back = pickle.loads(pickle.dumps(proxy))
    assert isinstance(back, types.MappingProxyType) and back == proxy
    assert isinstance(back["prusaslicer"], types.MappingProxyType)


def _filters_seen(_):
    return [(action, category.__name__) for action, message, category, module, _ in warnings.filters
            if message is None and module is None]


def test_workers_start_with_the_callers_warning_filters():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        warnings.simplefilter("error", DeprecationWarning)
        with workers(2) as pool:
            seen = pool.map(_filters_seen, [(0,), (1,)])
    mine = [f for f in seen[1] if f in (("error", "DeprecationWarning"), ("ignore", "RuntimeWarning"))]
    assert mine[:2] == [("error", "DeprecationWarning"), ("ignore", "RuntimeWarning")]  # the worker's


def _where(value, tag="sent"):
    if value < 0:
        raise ValueError(f"task {-value}")
    return value, tag, os.getpid()


def test_the_caller_takes_every_other_task_with_its_own_arguments_and_results_keep_their_order():
    with workers(2) as pool:
        out = pool.map(_where, [(i,) for i in range(5)], [(i, "here") for i in range(5)])
    assert [value for value, _, _ in out] == list(range(5))
    assert [tag for _, tag, _ in out] == ["here", "sent", "here", "sent", "here"]
    assert {pid for _, tag, pid in out if tag == "here"} == {os.getpid()}
    assert len({pid for _, tag, pid in out if tag == "sent"} - {os.getpid()}) == 1
    with pytest.raises(ValueError, match="task 2"):  # the caller's own error
        Workers(1).map(_where, [(1,), (-2,), (-3,)])


@pytest.mark.parametrize("failing, first", [((-1, -2), "task 1"), ((2, -3), "task 3"), ((-4, 3), "task 4")])
def test_the_first_error_in_task_order_is_raised_whichever_process_ran_it(failing, first):
    tasks = [(0,), (failing[0],), (failing[1],), (5,)]  # the worker runs tasks 1 and 3
    with pytest.raises(ValueError, match=first):
        with workers(2) as pool:
            pool.map(_where, tasks)


def test_a_fingers_checks_in_two_halves_give_the_rows_of_one_process(tmp_path):
    from fabgen.tasks import in_order
    from fabgen.validation import validate_files

    design = _design(tmp_path, "pair", [("a", [1.0, 2.0, 3.0]), ("b", [1.0, 1.5, 2.0, 3.0])])
    files = _tree(build(design, tmp_path / "out", jobs=1).out_dir)
    alone = validate_files(files, run=in_order)
    with workers(2) as pool:
        halves = validate_files(files, run=pool.map)
    assert halves.results == alone.results and len(alone.results) > 100 and halves.passed


def test_fingers_built_in_two_processes_give_the_same_bytes_as_one_after_another(tmp_path):
    design = _design(tmp_path, "pair", [("a", [1.0, 2.0, 3.0]), ("b", [1.0, 1.5, 2.0, 3.0])])
    alone = build(design, tmp_path / "one", jobs=1)
    side_by_side = build(design, tmp_path / "two", jobs=2)
    files = _tree(alone.out_dir)
    assert {"a/manifest.json", "b/manifest.json", "pair.xml"} <= set(files)
    assert _tree(side_by_side.out_dir) == files
    assert [s.finger.name for s in side_by_side.solutions] == ["a", "b"]
    assert side_by_side.manifests == alone.manifests
    for one, two in zip(alone.solutions, side_by_side.solutions):
        assert np.array_equal(one.infill.infill_pct, two.infill.infill_pct)


def test_a_finger_that_fails_in_a_worker_fails_the_build_as_it_does_in_process(tmp_path):
    design = _design(tmp_path, "bad", [("a", [1.0, 2.0, 3.0]), ("b", [1.0, 100.0, 1.0])])
    messages = []
    for jobs in (1, 2):
        with pytest.raises(SolveError) as caught:
            build(design, tmp_path / f"out-{jobs}", jobs=jobs)
        messages.append(str(caught.value))
        assert not (tmp_path / f"out-{jobs}" / "bad").exists()  # nothing half-written
    assert messages[0] == messages[1] and messages[0].startswith("fingers[1]: stiffness ratios span")


def test_the_command_builds_with_jobs_and_refuses_a_negative_count(tmp_path):
    design = _design(tmp_path, "pair", [("a", [1.0, 2.0, 3.0]), ("b", [2.0, 1.0, 3.0])])
    command = [sys.executable, "-m", "fabgen", "build", str(design), "-o", str(tmp_path / "out"), "-q"]
    done = subprocess.run(command + ["--jobs", "2"], capture_output=True, text=True, cwd=ROOT)
    assert done.returncode == 0, done.stderr
    assert "wrote" in done.stdout and (tmp_path / "out" / "pair" / "b" / "manifest.json").is_file()
    refused = subprocess.run(command + ["--jobs", "-1"], capture_output=True, text=True, cwd=ROOT)
    assert refused.returncode == 2 and "--jobs" in refused.stderr


def _dies(value, caller):
    if value == 1 and os.getpid() != caller:
        os._exit(3)  # a worker killed mid-task
    return value, os.getpid()


def test_a_task_whose_worker_dies_is_done_by_the_caller():
    with workers(2) as pool:
        out = pool.map(_dies, [(i, os.getpid()) for i in range(4)])
    assert [value for value, _ in out] == [0, 1, 2, 3]
    assert out[1][1] == os.getpid() and out[3][1] == os.getpid()  # the pool broke: redone here


def test_tasks_are_dealt_by_cost_to_the_least_loaded_process_and_in_turn_when_equal():
    pool = Workers(1)  # dealing needs no processes
    pool.count = 2
    assert pool.deal([1.0] * 5) == [0, 1, 0, 1, 0]
    assert pool.deal([300.0, 170.0, 130.0]) == [0, 1, 1]  # the multi plate alone, TPU and ABS together
    pool.count = 3
    assert pool.deal([5.0, 1.0, 1.0, 4.0, 2.0]) == [0, 2, 2, 1, 2]


def test_one_finger_shares_its_parts_plates_and_checks_and_gives_the_same_bytes(tmp_path):
    from conftest import SIXTH

    alone = _tree(build(SIXTH, tmp_path / "one", jobs=1).out_dir)
    shared = _tree(build(SIXTH, tmp_path / "two", jobs=2).out_dir)
    assert shared == alone and any(name.endswith("-multi.3mf") for name in alone)


def test_a_fingers_report_drawn_on_the_worker_beside_its_checks_gives_the_same_bytes(tmp_path):
    curl = ROOT / "templates" / "fingertip-curl.yaml"
    alone = _tree(build(curl, tmp_path / "one", jobs=1).out_dir)
    shared = _tree(build(curl, tmp_path / "two", jobs=2).out_dir)
    assert shared == alone
    assert any("/report/" in name for name in alone) and any(name.endswith(".glb") for name in alone)


def test_a_submitted_task_runs_on_the_worker_or_in_the_caller_when_there_is_none_or_it_died():
    assert Workers(1).submit(_where, 3).result() == (3, "sent", os.getpid())
    with workers(2) as pool:
        value, _, pid = pool.submit(_where, 4).result()
        assert value == 4 and pid != os.getpid()
        assert pool.submit(_dies, 1, os.getpid()).result() == (1, os.getpid())


def test_after_a_worker_died_every_later_task_is_done_by_the_caller():
    with workers(2) as pool:
        pool.map(_dies, [(i, os.getpid()) for i in range(2)])  # breaks the pool
        later = pool.map(_where, [(i,) for i in range(3)])
        drawn = pool.submit(_where, 7).result()
    assert [pid for _, _, pid in later] == [os.getpid()] * 3 and drawn[0] == 7 and drawn[2] == os.getpid()
