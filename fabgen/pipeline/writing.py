"""The only writer: atomic files and folder trees, staged, swapped under a lock, recovered.

Every file fabgen writes goes through :func:`_write_tree` (a folder of files: staged beside the
target, swapped in under an exclusive lock, the old one removed; a killed swap is recovered by the
next command) or :func:`_write_file` (one file: a fresh file in the same folder, renamed over).
"""

from __future__ import annotations

import os
import re
import secrets
import shutil
from contextlib import contextmanager
from pathlib import Path






def _write_tree(target: Path, files: dict[str, bytes]) -> None:
    """Write ``files`` into a fresh folder beside ``target``, then swap it into place.

    The steps, under an exclusive lock on ``target``'s parent folder (so two
    builds into one ``--out`` never interleave their files):

    1. *recover*: what a killed swap left beside ``target`` is finished first
       (:func:`_recover_locked`: a lost output comes back from its old copy);
    2. *stage*: every file into ``.<name>.new-<pid>-<random>``;
    3. *swap*: ``target`` -> ``.<name>.old-<pid>``, then the staging folder ->
       ``target``; between the two renames ``target`` is missing, and the next
       fabgen command (build, validate, report) restores it before anything else;
    4. *clean*: the old copy goes.

    When a step raises, the staging folder goes, the old output is put back
    and the parent folders this call made are removed: a failed build leaves
    nothing behind. Folders and files get the permissions the user's umask
    gives (``os.mkdir`` and ``open`` apply it; ``tempfile.mkdtemp`` would leave 0700).
    """
    made = _make_folders(target.parent)
    staging = old = None
    try:
        with _locked(target.parent):
            _recover_locked(target.parent, target.name)
            staging, _ = _fresh(target.parent, f".{target.name}.new-{os.getpid()}-", os.mkdir)
            for relative, data in sorted(files.items()):
                path = staging / relative
                path.parent.mkdir(parents=True, exist_ok=True)
                path.write_bytes(data)
            if target.exists():
                old = target.with_name(f".{target.name}.old-{os.getpid()}")
                os.replace(target, old)
            os.replace(staging, target)
            staging = None
            if old is not None:  # what cannot go now goes with the next command's recovery
                shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        if staging is not None:
            shutil.rmtree(staging, ignore_errors=True)
        if old is not None and not target.exists():
            os.replace(old, target)
        _remove_empty(made)
        raise


#: what a swap leaves when its process dies: ``.<name>.new-<pid>-<hex>`` (staging),
#: ``.<name>.old-<pid>`` (the previous output), and the staging folders of fabgen
#: before the lock, ``.<name>.<8 hex>``
_LEFTOVER = re.compile(r"\.(?P<name>.+)\.(?:new-\d+-[0-9a-f]+|(?P<old>old-\d+)|[0-9a-f]{8})")


def _leftovers(folder: Path, name: str | None = None) -> list[tuple[Path, str, bool]]:
    """(path, the output's name, is an old copy) of every leftover folder in ``folder``."""
    try:
        entries = sorted(os.scandir(folder), key=lambda e: e.name)
    except OSError:
        return []
    out = []
    for entry in entries:
        match = _LEFTOVER.fullmatch(entry.name)
        if match and (name is None or match["name"] == name) and entry.is_dir(follow_symlinks=False):
            out.append((Path(entry.path), match["name"], match["old"] is not None))
    return out


def _recover_locked(folder: Path, name: str | None = None) -> None:
    """Finish killed swaps in ``folder`` (its lock held, so no live process is in one).

    An output that is missing comes back from its newest old copy; every
    other old copy and every staging folder is removed.
    """
    found = _leftovers(folder, name)
    olds: dict[str, list[Path]] = {}
    for path, output, is_old in found:
        if is_old:
            olds.setdefault(output, []).append(path)
        else:
            shutil.rmtree(path)
    for output, paths in olds.items():
        paths.sort(key=lambda p: p.stat().st_mtime)
        if not (folder / output).exists():
            os.replace(paths.pop(), folder / output)
        for path in paths:
            shutil.rmtree(path)


def _recover(folder: Path, name: str | None = None) -> None:
    """:func:`_recover_locked` under ``folder``'s lock, when there is anything to recover."""
    if _leftovers(folder, name):
        with _locked(folder):
            _recover_locked(folder, name)


def _recover_tree(root: Path) -> None:
    """Before a command reads a build folder: restore it if a killed swap lost it, and finish the
    swaps left in it or in its fingers' folders (``fabgen report`` swaps each ``report/``).

    Best effort: a folder this user may not change is read as it is.
    """
    try:
        _recover(root.parent, root.name)
        for here, folders, _ in os.walk(root, followlinks=False):
            if any(_LEFTOVER.fullmatch(f) for f in folders):
                _recover(Path(here))
            folders[:] = [] if Path(here) != root else \
                [f for f in folders if not _LEFTOVER.fullmatch(f)]
    except OSError:
        return


@contextmanager
def _locked(folder: Path):
    """Hold an exclusive ``flock`` on ``folder`` itself (no lock file to leave behind).

    The kernel drops the lock when its process dies. Without ``fcntl`` (not
    POSIX) there is no lock.
    """
    try:
        import fcntl
    except ImportError:  # pragma: no cover (Windows)
        yield
        return
    fd = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0) | getattr(os, "O_CLOEXEC", 0))
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)


def _write_file(path: Path, data: bytes) -> None:
    """Write one file atomically (a new file in the same folder, then renamed over ``path``).

    The file gets the permissions the umask gives (``tempfile.mkstemp`` would leave
    0600); parent folders this call made are removed again when it fails.
    """
    made = _make_folders(path.parent)
    temporary = None
    try:
        flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0)
        temporary, handle = _fresh(path.parent, f".{path.name}.", lambda p: os.open(p, flags, 0o666))
        with os.fdopen(handle, "wb") as stream:
            stream.write(data)
        os.replace(temporary, path)
    except BaseException:
        if temporary is not None:
            temporary.unlink(missing_ok=True)
        _remove_empty(made)
        raise


def write_file(path: str | Path, data: bytes) -> None:
    """Write one whole file atomically (a sweep's table, when it starts and ends)."""
    _write_file(Path(path), data)


def append_line(path: str | Path, line: str) -> None:
    """Append one line (it must end in a newline) to an existing file in a single ``write``.

    The file is opened with ``O_APPEND`` and the line written by one
    ``os.write`` of all its bytes, then synced: a process killed with SIGKILL
    either wrote the whole line or none of it (the kernel finishes a write to a
    regular file before the signal is acted on); only a crash of the machine
    can leave part of a line, which the reader then drops
    (:func:`fabgen.sweep.rows.read_table`).
    """
    data = line.encode("utf-8")
    if not data.endswith(b"\n"):
        raise ValueError("a line must end in a newline")
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | getattr(os, "O_CLOEXEC", 0))
    try:
        written = os.write(fd, data)
        if written != len(data):  # a full disk: take the part back out
            os.ftruncate(fd, os.fstat(fd).st_size - written)
            raise OSError(f"{path}: wrote {written} of {len(data)} bytes")
        os.fsync(fd)
    finally:
        os.close(fd)


def _make_folders(folder: Path) -> list[Path]:
    """Make ``folder`` and its missing parents; the ones made, deepest first."""
    missing = []
    while not folder.exists() and folder != folder.parent:
        missing.append(folder)
        folder = folder.parent
    try:
        for path in reversed(missing):
            path.mkdir(exist_ok=True)
    except BaseException:
        _remove_empty(missing)
        raise
    return missing


def _remove_empty(folders: list[Path]) -> None:
    """Remove ``folders`` (deepest first) while they are empty."""
    for folder in folders:
        try:
            folder.rmdir()
        except FileNotFoundError:
            continue
        except OSError:
            return


def _fresh(folder: Path, prefix: str, make):
    """``make(path)`` on a new name ``folder/<prefix><random>``: ``(path, what make returned)``."""
    for _ in range(100):
        path = folder / f"{prefix}{secrets.token_hex(4)}"
        try:
            return path, make(path)
        except FileExistsError:
            continue
    raise FileExistsError(f"no free temporary name in {folder}")
