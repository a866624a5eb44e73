"""The output swap survives a kill or an error at any step (issue 14 §4).

:func:`fabgen.pipeline._write_tree` stages, swaps and cleans under a lock on the
output's parent folder. Every file-system call it makes (``os.mkdir``,
``Path.write_bytes``, ``os.replace``, and ``os.unlink`` / ``os.rmdir`` inside
``rmtree``) is a step: a child process is killed (SIGKILL) just before the N-th,
for every N, and an exception is raised there in-process. After each, the output
path holds the old or the new complete output, or the next fabgen command puts
the old one back before anything else; and nothing else is left beside it.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import fabgen.pipeline as pipeline
from fabgen.pipeline import _recover_tree, _write_tree

from conftest import ROOT, SIXTH

OLD = {"sixth/manifest.json": b"old manifest", "sixth/parts/link-00-base.stl": b"A" * 300,
       "sixth/report/stiffness.png": b"png", "thumb/manifest.json": b"old thumb"}
NEW = {"sixth/manifest.json": b"new manifest", "sixth/parts/link-01-tip.stl": b"B" * 200,
       "sixth/profiles/abs.ini": b"ini", "index.txt": b"new"}
#: the calls that change the file system, as the child counts them
STEPS = ("os.mkdir", "os.replace", "os.unlink", "os.rmdir", "Path.write_bytes")

CHILD = textwrap.dedent("""
    import os, signal, sys, shutil, json
    from pathlib import Path
    import fabgen.pipeline as pipeline

    target, files, at, mode = Path(sys.argv[1]), json.loads(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
    count = [0]

    def step(name, real):
        def wrapped(*args, **kwargs):
            count[0] += 1
            if count[0] == at:
                if mode == "kill":
                    os.kill(os.getpid(), signal.SIGKILL)
                raise OSError(5, f"injected at {name}")
            return real(*args, **kwargs)
        return wrapped

    for name in ("mkdir", "replace", "unlink", "rmdir"):
        setattr(os, name, step("os." + name, getattr(os, name)))
    Path.write_bytes = step("Path.write_bytes", Path.write_bytes)
    pipeline._write_tree(target, {k: v.encode("latin-1") for k, v in files.items()})
    print(count[0])
""")


def tree(folder: Path) -> dict[str, bytes]:
    return {p.relative_to(folder).as_posix(): p.read_bytes()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def child(target: Path, files: dict, at: int, mode: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    text = json.dumps({k: v.decode("latin-1") for k, v in files.items()})
    return subprocess.run([sys.executable, "-c", CHILD, str(target), text, str(at), mode],
                          capture_output=True, text=True, env=env, timeout=120)


def test_a_kill_before_any_step_leaves_old_or_new_and_the_next_command_cleans_up(tmp_path):
    out = tmp_path / "out"
    target = out / "design"
    kills = 0
    for at in range(1, 200):
        shutil.rmtree(out, ignore_errors=True)
        _write_tree(target, OLD)
        done = child(target, NEW, at, "kill")
        if done.returncode == 0:  # no N-th step: the write went through
            assert tree(target) == NEW and [p.name for p in out.iterdir()] == ["design"]
            assert int(done.stdout) == at - 1  # every step before was a kill point
            break
        assert done.returncode == -signal.SIGKILL, done.stderr
        kills += 1
        state = tree(target) if target.exists() else None
        assert state in (OLD, NEW, None), (at, state)
        if state is None:  # killed between the two renames: the old copy is there to restore
            assert any(p.name.startswith(".design.old-") for p in out.iterdir())
        _recover_tree(target)  # what every command does first
        assert tree(target) in (OLD, NEW), at
        assert [p.name for p in out.iterdir()] == ["design"], (at, sorted(out.iterdir()))
    assert kills >= len(OLD) + len(NEW) + 3  # files, the staging folder, two renames, the clean-up


def test_an_error_at_any_step_rolls_back_at_once(tmp_path):
    out = tmp_path / "out"
    target = out / "design"
    for at in range(1, 200):
        shutil.rmtree(out, ignore_errors=True)
        _write_tree(target, OLD)
        done = child(target, NEW, at, "raise")
        if done.returncode == 0:
            break
        assert "injected at" in done.stderr, done.stderr
        assert tree(target) in (OLD, NEW), at  # never missing: the error path puts it back
        _recover_tree(target)
        assert [p.name for p in out.iterdir()] == ["design"], at
    else:
        pytest.fail("the write never completed")


def test_a_first_write_killed_leaves_nothing_once_recovered(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    for at in (1, 2, 3, 4):
        done = child(out / "design", NEW, at, "kill")
        assert done.returncode == -signal.SIGKILL
        _recover_tree(out / "design")
        assert list(out.iterdir()) == []


def test_leftovers_of_dead_processes_are_cleaned_by_the_next_build(tmp_path):
    out = tmp_path / "out"
    built = pipeline.build(SIXTH, out, report=False)
    for name in (".soft-sixthfinger.new-99999-0badf00d", ".soft-sixthfinger.old-99999",
                 ".soft-sixthfinger.deadbeef", ".other.new-1-00000000"):  # the last: fabgen < 14
        (out / name / "sixth").mkdir(parents=True)
        (out / name / "sixth" / "manifest.json").write_text("{}")
    (out / ".notes.txt").write_text("not fabgen's")  # a file of the user's is left alone
    pipeline.build(SIXTH, out, report=False)
    assert sorted(p.name for p in out.iterdir()) == [".notes.txt", "soft-sixthfinger"]
    assert tree(built.out_dir)["sixth/manifest.json"].startswith(b"{")


@pytest.mark.parametrize("command", ["validate", "report", "build"])
def test_a_build_killed_between_the_renames_is_restored_by_the_next_command(tmp_path, command):
    """The real thing: `fabgen build` SIGKILLed with its output moved aside; the next command runs."""
    out = tmp_path / "out"
    before = tree(pipeline.build(SIXTH, out, report=False).out_dir)
    script = textwrap.dedent(f"""
        import os, signal
        real = os.replace
        calls = []
        def replace(*args):
            calls.append(args)
            if len(calls) == 2:  # the output is at .<name>.old-<pid>, the new one still staged
                os.kill(os.getpid(), signal.SIGKILL)
            return real(*args)
        os.replace = replace
        from fabgen.pipeline import build
        build({str(SIXTH)!r}, {str(out)!r}, report=False)
    """)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    killed = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, timeout=300)
    assert killed.returncode == -signal.SIGKILL, killed.stderr
    assert not (out / "soft-sixthfinger").exists()
    folder = str(out / "soft-sixthfinger")
    args = {"validate": ["validate", folder], "report": ["report", folder],
            "build": ["build", str(SIXTH), "-o", str(out), "-q", "--no-report"]}[command]
    done = subprocess.run([sys.executable, "-m", "fabgen", *args], env=env, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    assert sorted(p.name for p in out.iterdir()) == ["soft-sixthfinger"]
    after = tree(out / "soft-sixthfinger")
    if command == "report":
        after = {k: v for k, v in after.items() if "/report/" not in k}
    assert after == before


CONCURRENT = textwrap.dedent("""
    import sys, time
    from pathlib import Path
    import fabgen.pipeline as pipeline
    real = Path.write_bytes
    def slow(self, data):
        time.sleep(0.002)
        return real(self, data)
    Path.write_bytes = slow
    target, tag = Path(sys.argv[1]), sys.argv[2]
    files = {f"f/parts/{tag}-{i:02d}.stl": tag.encode() * 50 for i in range(40)}
    files["f/manifest.json"] = tag.encode()
    for _ in range(6):
        pipeline._write_tree(target, files)
""")


def test_two_concurrent_writes_into_one_output_never_interleave(tmp_path):
    target = tmp_path / "out" / "design"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    writers = [subprocess.Popen([sys.executable, "-c", CONCURRENT, str(target), tag], env=env,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE) for tag in ("a", "b")]
    for writer in writers:
        _, err = writer.communicate(timeout=300)
        assert writer.returncode == 0, err.decode()
    files = tree(target)
    tags = {name.split("/")[-1][0] for name in files if name.endswith(".stl")}
    assert len(tags) == 1 and len(files) == 41, sorted(files)[:5]  # one writer's files, all of them
    assert files["f/manifest.json"].decode() == tags.pop()
    assert [p.name for p in target.parent.iterdir()] == ["design"]


def test_the_lock_leaves_no_file_behind(tmp_path):
    _write_tree(tmp_path / "design", OLD)
    _write_tree(tmp_path / "design", NEW)
    assert [p.name for p in tmp_path.iterdir()] == ["design"]
