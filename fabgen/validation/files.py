"""Which files of a build folder validate reads, within which caps, and which it reports as unlisted.

``fabgen validate`` reads each ``manifest.json`` below the folder it is given,
the parts and plates that manifest lists, and the files fabgen writes after
the manifest (:data:`WRITTEN_AFTER_MANIFEST`, :data:`WRITTEN_BESIDE_FINGERS`),
each within its cap in :data:`READ_LIMITS`, and nothing else. Every other file
in a finger's folder is *unlisted*: a warning, or a failed ``files.unlisted``
check with ``--strict`` (an unlisted ``link-99-evil.stl`` is not a part
fabgen made).

A path a manifest gives must stay inside the finger's folder
(:func:`inside_path`): no absolute path, no ``..``, no back-slash.
"""

from __future__ import annotations

import os
import stat
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Iterator, Mapping

from ..errors import ValidationInputError
from ..manifest import FingerManifest, read_manifest

MIB = 1024 * 1024


@dataclass(frozen=True)
class ReadLimits:
    """What validate reads of a folder (the README's "Limits" states the same numbers).

    Each cap is several times what fabgen writes for the largest finger it
    builds (100 modules, 1000 samples): a manifest of about 5 MB, STLs of at most
    about 35 kB (a crossing link), plates of about 0.3 MB, about 12 MB in all
    (zip entries: :data:`fabgen.export.zipread.ZIP_LIMITS`). At the caps a
    finger's check stays within about 250 MB (tests/hostile.py).
    """

    manifest_bytes: int = 16 * MIB
    stl_bytes: int = 1 * MIB
    plate_bytes: int = 8 * MIB  # a 3MF file
    other_bytes: int = 16 * MIB  # the report's figures, a simulation model, an assembly
    finger_bytes: int = 32 * MIB  # everything read for one finger (fingers are checked one by one)
    entries: int = 20_000  # files and folders below the folder given
    depth: int = 8  # folders below the folder given (fabgen writes 3)


READ_LIMITS = ReadLimits()

#: files fabgen writes in a finger's folder after (and from) its manifest, which the manifest
#: therefore does not list: the report (``fabgen report``, ``build --report``), the finger's
#: MuJoCo model and its assembly; ``{finger}`` is the finger's name
WRITTEN_AFTER_MANIFEST = tuple(
    [f"report/{stem}.{fmt}" for stem in ("fingertip-path", "stiffness", "tracking-error",
                                         "per-sample-stiffness", "grasp-force") for fmt in ("png", "svg")]
    + ["report/trajectory.csv", "{finger}.xml", "assembly.glb", "assembly.html"])
#: files fabgen writes in a design's folder beside its fingers' folders; ``{design}`` is its name
WRITTEN_BESIDE_FINGERS = ("{design}.xml", "assembly.glb", "assembly.html")


def inside_path(value: str) -> bool:
    """Whether a manifest's path is a plain relative path that stays in the finger's folder."""
    if not value or len(value) > 1024 or "\\" in value or not value.isprintable():
        return False
    parts = value.split("/")
    return all(p not in ("", ".", "..") and len(p) <= 255 for p in parts)


def listed_files(manifest: FingerManifest) -> dict[str, str]:
    """Every file a manifest lists, by its path in the finger's folder -> the field that lists it."""
    out = {"manifest.json": "manifest.json"}
    for i, part in enumerate(manifest.parts):
        out.setdefault(part.file, f"parts[{i}].file")
    for i, plate in enumerate(manifest.plates):
        out.setdefault(plate.file, f"plates[{i}].file")
    for i, joint in enumerate(manifest.joints):
        out.setdefault(joint.flexure_part, f"joints[{i}].flexure_part")
        out.setdefault(joint.link_part, f"joints[{i}].link_part")
        out.setdefault(joint.plate.file, f"joints[{i}].plate.file")
    for i, profile in enumerate(manifest.profiles):
        out.setdefault(profile, f"profiles[{i}]")
    return out


def read_plan(manifest: FingerManifest) -> dict[str, tuple[str, int]]:
    """The files of a finger that validate reads: path -> (field or "written after", cap in bytes)."""
    caps = {part.file: (f"parts[{i}].file", READ_LIMITS.stl_bytes) for i, part in enumerate(manifest.parts)}
    caps.update({plate.file: (f"plates[{i}].file", READ_LIMITS.plate_bytes)
                 for i, plate in enumerate(manifest.plates)})
    return caps


def written_after(manifest: FingerManifest) -> tuple[str, ...]:
    """The names of :data:`WRITTEN_AFTER_MANIFEST` for this finger."""
    return tuple(name.replace("{finger}", manifest.finger) for name in WRITTEN_AFTER_MANIFEST)


def written_beside(manifests: Iterable[FingerManifest]) -> tuple[str, ...]:
    """The names of :data:`WRITTEN_BESIDE_FINGERS` for the designs these fingers come from."""
    designs = sorted({m.design.name for m in manifests})
    return tuple(sorted({name.replace("{design}", d) for d in designs for name in WRITTEN_BESIDE_FINGERS}))


def known_files(manifest: FingerManifest) -> set[str]:
    """Every file a finger's folder may hold: what its manifest lists and what fabgen writes after it."""
    return set(listed_files(manifest)) | set(written_after(manifest))


def unlisted(listing: Iterable[str], known: Mapping[str, set[str]],
             beside: Iterable[str]) -> list[tuple[str, str]]:
    """Files of ``listing`` that no manifest lists and fabgen does not write: (finger prefix, path).

    ``known``: by finger prefix ('' or ``"sixth/"``), :func:`known_files`. A file
    belongs to the finger whose folder holds it most closely; a file in no
    finger's folder must be one of ``beside`` (:func:`written_beside`).
    """
    beside = set(beside)
    prefixes = sorted(known, key=len, reverse=True)
    out = []
    for name in sorted(listing):
        prefix = next((p for p in prefixes if name.startswith(p)), None)
        if prefix is None:
            if name not in beside:
                out.append(("", name))
        elif name[len(prefix):] not in known[prefix]:
            out.append((prefix, name))
    return out


# ---------------------------------------------------------------- reading a folder

@dataclass(frozen=True, eq=False)
class FolderFinger:
    """One finger of a build folder, as validate reads it."""

    prefix: str  # its folder below the folder given: "" or "sixth/"
    manifest: FingerManifest
    files: dict[str, bytes]  # its manifest, parts, plates and later files, by path below the folder given


@dataclass(frozen=True, eq=False)
class BuildFolder:
    """A build folder as found (:func:`open_build`): its listing, and its fingers read one at a time."""

    root: Path
    listing: tuple[str, ...]  # every file below the folder, read or not (relative POSIX paths)

    @property
    def prefixes(self) -> tuple[str, ...]:
        return tuple(name[: -len("manifest.json")] for name in self.listing
                     if name == "manifest.json" or name.endswith("/manifest.json"))

    def manifest(self, prefix: str) -> FingerManifest:
        """The manifest of the finger in folder ``prefix``, read within its cap."""
        name = f"{prefix}manifest.json"
        return read_manifest(_read_inside(self.root, name, READ_LIMITS.manifest_bytes), name)

    def fingers(self) -> Iterator[FolderFinger]:
        """Each finger with what validate reads of it (:func:`read_finger`), one after the other."""
        present = set(self.listing)
        for prefix in self.prefixes:
            yield read_finger(self.root, prefix, present)

    def read_all(self) -> dict[str, bytes]:
        """Every finger's files at once (for ``fabgen report`` and tests; validate reads one by one)."""
        files: dict[str, bytes] = {}
        for finger in self.fingers():
            files.update(finger.files)
            if sum(map(len, files.values())) > 2 * READ_LIMITS.finger_bytes:
                raise ValidationInputError(f"{self.root}: its fingers' files add up to more than "
                                           f"{2 * READ_LIMITS.finger_bytes} bytes, read together")
        return files


def open_build(folder: str | Path) -> BuildFolder:
    """A build folder's listing (:func:`_walk`): no file is read yet."""
    root = Path(folder)
    if not root.is_dir():
        raise ValidationInputError(f"{root}: not a folder")
    return BuildFolder(root=root, listing=tuple(_walk(root, READ_LIMITS)))


def read_finger(root: Path, prefix: str, present: set[str]) -> FolderFinger:
    """The files of one finger that validate reads, each within its cap, together within
    :attr:`ReadLimits.finger_bytes`.

    Its ``manifest.json``, then only the parts and plates that manifest lists
    and the files fabgen writes after it, and those fabgen writes beside the
    fingers. Every path the manifest gives must stay in the finger's folder;
    no symbolic link is followed out of ``root``. Anything that cannot be read
    is one :class:`~fabgen.errors.ValidationInputError` (exit 2).
    """
    name = f"{prefix}manifest.json"
    files = {name: _read_inside(root, name, READ_LIMITS.manifest_bytes)}
    manifest = read_manifest(files[name], name)
    for path, field in listed_files(manifest).items():
        if not inside_path(path):
            raise ValidationInputError(f"{name}: {field}: {path[:80]!r} is not a path inside the "
                                       "finger's folder")
    wanted = {prefix + path: cap for path, (_, cap) in read_plan(manifest).items()}
    wanted.update({prefix + path: READ_LIMITS.other_bytes for path in written_after(manifest)})
    wanted.update({path: READ_LIMITS.other_bytes for path in written_beside([manifest])})
    total = len(files[name])
    for path, cap in sorted(wanted.items()):
        if path in present and path not in files:
            files[path] = _read_inside(root, path, cap)
            total += len(files[path])
            if total > READ_LIMITS.finger_bytes:
                raise ValidationInputError(f"{prefix or root.name + '/'}: the files of one finger add up "
                                           f"to more than the {READ_LIMITS.finger_bytes} bytes validate reads")
    return FolderFinger(prefix=prefix, manifest=manifest, files=files)


def _walk(root: Path, limits) -> list[str]:
    """Every entry below ``root`` that is not a folder (links not followed), sorted; capped in number and depth."""
    names: list[str] = []
    entries = 0

    def refuse(error: OSError) -> None:
        raise ValidationInputError(f"{error.filename}: cannot list: {error.strerror}")

    for here, folders, found in os.walk(root, onerror=refuse, followlinks=False):
        relative = Path(here).relative_to(root)
        depth = len(relative.parts)
        entries += len(folders) + len(found)
        if entries > limits.entries:
            raise ValidationInputError(f"{root}: more than {limits.entries} files and folders: not a "
                                       "fabgen build output")
        if depth > limits.depth:
            raise ValidationInputError(f"{root / relative}: folders nested more than {limits.depth} "
                                       "deep: not a fabgen build output")
        links = [f for f in folders if os.path.islink(os.path.join(here, f))]
        names += [(relative / f).as_posix() for f in found + links]
        folders.sort()
    return sorted(names)


def _read_inside(root: Path, relative: str, limit: int) -> bytes:
    """The bytes of regular file ``root/relative``, at most ``limit``; never through a link out of ``root``."""
    path = root / relative
    real, real_root = os.path.realpath(path), os.path.realpath(root)
    if os.path.commonpath([real, real_root]) != real_root:
        raise ValidationInputError(f"{relative}: a symbolic link out of {root}: validate does not "
                                   "follow links out of the folder it is given")
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOFOLLOW", 0) | \
        getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(real, flags)
    except OSError as error:
        raise ValidationInputError(f"{relative}: cannot read: {error.strerror}") from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise ValidationInputError(f"{relative}: not a regular file")
        if info.st_size > limit:
            raise ValidationInputError(f"{relative} has {info.st_size} bytes, more than the {limit} "
                                       "validate reads of such a file")
        chunks, total = [], 0
        while total <= limit:
            chunk = os.read(fd, min(1 << 20, limit + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
    except OSError as error:
        raise ValidationInputError(f"{relative}: cannot read: {error.strerror}") from None
    finally:
        os.close(fd)
    if total > limit:
        raise ValidationInputError(f"{relative} has more than the {limit} bytes validate reads of such a file")
    return b"".join(chunks)


__all__ = ["BuildFolder", "FolderFinger", "READ_LIMITS", "ReadLimits", "WRITTEN_AFTER_MANIFEST",
           "WRITTEN_BESIDE_FINGERS", "inside_path", "known_files", "listed_files", "open_build",
           "read_finger", "read_plan", "unlisted", "written_after", "written_beside"]
