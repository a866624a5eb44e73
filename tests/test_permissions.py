"""What fabgen writes gets the permissions the user's umask gives, and a failed write leaves nothing."""

import os
import stat

import pytest

import fabgen.pipeline as pipeline
from fabgen.pipeline import _write_file, _write_tree, build

from conftest import SIXTH


@pytest.fixture
def umask():
    """Set the process umask for one test, and restore it."""
    saved = os.umask(0o022)
    os.umask(saved)

    def set_mask(mask: int) -> int:
        os.umask(mask)
        return mask

    yield set_mask
    os.umask(saved)


def mode(path) -> int:
    return stat.S_IMODE(os.stat(path).st_mode)


@pytest.mark.parametrize("mask", [0o022, 0o077, 0o002])
def test_tree_folders_and_files_follow_the_umask(tmp_path, umask, mask):
    umask(mask)
    target = tmp_path / "new" / "design"
    _write_tree(target, {"finger/parts/a.stl": b"a", "finger/manifest.json": b"{}"})
    for folder in (tmp_path / "new", target, target / "finger", target / "finger" / "parts"):
        assert mode(folder) == 0o777 & ~mask, folder
    for file in (target / "finger" / "parts" / "a.stl", target / "finger" / "manifest.json"):
        assert mode(file) == 0o666 & ~mask, file
    _write_tree(target, {"b.txt": b"b"})  # the swap keeps them too
    assert mode(target) == 0o777 & ~mask and mode(target / "b.txt") == 0o666 & ~mask
    assert sorted(p.name for p in target.parent.iterdir()) == ["design"]


@pytest.mark.parametrize("mask", [0o022, 0o077])
def test_a_single_file_follows_the_umask(tmp_path, umask, mask):
    umask(mask)
    path = tmp_path / "reports" / "validate.json"
    _write_file(path, b"{}")
    assert mode(path) == 0o666 & ~mask and mode(path.parent) == 0o777 & ~mask
    _write_file(path, b"[]")
    assert path.read_bytes() == b"[]" and mode(path) == 0o666 & ~mask
    assert [p.name for p in path.parent.iterdir()] == ["validate.json"]


def test_a_build_under_umask_022_writes_0755_and_0644(tmp_path, umask):
    umask(0o022)
    result = build(SIXTH, tmp_path / "out", report=False)
    assert mode(tmp_path / "out") == 0o755 and mode(result.out_dir) == 0o755
    assert {mode(p) for p in result.out_dir.rglob("*") if p.is_dir()} == {0o755}
    assert {mode(p) for p in result.files} == {0o644}


def no_space(*args):
    raise OSError(28, "No space left on device")


def test_a_failed_write_removes_the_folders_it_made(tmp_path, monkeypatch):
    target = tmp_path / "a" / "b" / "design"
    monkeypatch.setattr(pipeline.writing.Path, "write_bytes", no_space)
    with pytest.raises(OSError):
        _write_tree(target, {"x.stl": b"x"})
    assert list(tmp_path.iterdir()) == []
    monkeypatch.undo()
    monkeypatch.setattr(pipeline.writing.os, "fdopen", no_space)
    with pytest.raises(OSError):
        _write_file(tmp_path / "c" / "report.json", b"{}")
    assert list(tmp_path.iterdir()) == []


def test_a_failed_write_keeps_folders_it_did_not_make(tmp_path, monkeypatch):
    (tmp_path / "out").mkdir()
    monkeypatch.setattr(pipeline.writing.Path, "write_bytes", no_space)
    with pytest.raises(OSError):
        _write_tree(tmp_path / "out" / "design", {"x.stl": b"x"})
    assert [p.name for p in tmp_path.iterdir()] == ["out"] and not list((tmp_path / "out").iterdir())
