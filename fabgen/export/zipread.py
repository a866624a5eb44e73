"""Reading a zip package (a 3MF plate) within stated bounds, for ``fabgen validate``.

A zip says in its central directory how large each entry inflates to; a few
megabytes of deflated zeros can claim gigabytes. :func:`read_entries` checks
every entry's declared size and compression ratio against :data:`ZIP_LIMITS`
before it inflates a byte, inflates only the entries asked for, in chunks of
:attr:`ZipLimits.chunk_bytes`, and stops at the declared size (an entry that
inflates to more, or to a wrong CRC, is refused). Every problem, a corrupt
deflate stream included, is one :class:`~fabgen.errors.ExportError` naming the
entry, never a ``zlib.error``.

The limits hold fabgen's own plates many times over: the largest entry a
30-module finger writes, the ABS plate's ``3D/3dmodel.model``, is about 0.7 MB
and deflates about 20:1.
"""

from __future__ import annotations

import io
import zipfile
import zlib
from collections.abc import Iterable
from dataclasses import dataclass

from fabgen.errors import ExportError


@dataclass(frozen=True)
class ZipLimits:
    """What a zip package may hold (the README's "Limits" states the same numbers)."""

    entries: int = 64  # fabgen writes 7
    entry_bytes: int = 4 * 1024 * 1024  # declared inflated size of one entry
    total_bytes: int = 8 * 1024 * 1024  # of all entries together
    ratio: float = 200.0  # inflated : deflated size of one entry (deflate reaches about 1032:1)
    chunk_bytes: int = 64 * 1024  # inflated per read


ZIP_LIMITS = ZipLimits()
_METHODS = {zipfile.ZIP_STORED: "stored", zipfile.ZIP_DEFLATED: "deflated"}
#: what zipfile and zlib raise on damaged data (zipfile raises NotImplementedError for a compression
#: method it does not support, e.g. a tampered entry's: caught here, not a stub)
_BROKEN = (zipfile.BadZipFile, zlib.error, EOFError, ValueError, OSError, NotImplementedError,
           RuntimeError, IndexError, KeyError)


def _name(info: zipfile.ZipInfo) -> str:
    text = info.filename
    return repr(text[:60]) if not text.isprintable() or len(text) > 60 else text


def _check(infos: list[zipfile.ZipInfo], limits: ZipLimits) -> None:
    """Refuse before reading: too many entries, a declared size or ratio over its cap, an odd entry."""
    if len(infos) > limits.entries:
        raise ExportError(f"zip holds {len(infos)} entries, more than the {limits.entries} allowed")
    seen: set[str] = set()
    total = 0
    for info in infos:
        name = _name(info)
        if info.filename in seen:
            raise ExportError(f"zip holds two entries named {name}")
        seen.add(info.filename)
        if info.flag_bits & 0x1:
            raise ExportError(f"zip entry {name} is encrypted")
        if info.compress_type not in _METHODS:
            raise ExportError(f"zip entry {name} uses compression method {info.compress_type}; "
                              f"only {' and '.join(_METHODS.values())} entries are read")
        if info.file_size > limits.entry_bytes:
            raise ExportError(f"zip entry {name} declares {info.file_size} bytes, more than the "
                              f"{limits.entry_bytes} an entry may have")
        ratio = info.file_size / max(info.compress_size, 1)
        if ratio > limits.ratio:
            raise ExportError(f"zip entry {name} inflates {ratio:.0f}:1 ({info.compress_size} to "
                              f"{info.file_size} bytes), more than the {limits.ratio:g}:1 allowed")
        total += info.file_size
        if total > limits.total_bytes:
            raise ExportError(f"zip entries declare more than the {limits.total_bytes} bytes a "
                              "package may hold together")


def _inflate(archive: zipfile.ZipFile, info: zipfile.ZipInfo, limits: ZipLimits) -> bytes:
    """One entry, inflated chunk by chunk, never past its declared size (zipfile checks the CRC)."""
    chunks, total = [], 0
    with archive.open(info) as stream:
        while True:
            chunk = stream.read(limits.chunk_bytes)
            if not chunk:
                break
            total += len(chunk)
            if total > info.file_size:
                raise ExportError(f"zip entry {_name(info)} inflates to more than its declared "
                                  f"{info.file_size} bytes")
            chunks.append(chunk)
    if total != info.file_size:
        raise ExportError(f"zip entry {_name(info)} inflates to {total} bytes, not its declared "
                          f"{info.file_size}")
    return b"".join(chunks)


def read_entries(data: bytes, names: Iterable[str], limits: ZipLimits = ZIP_LIMITS) -> dict[str, bytes]:
    """The entries of zip ``data`` named in ``names`` that it holds, within ``limits``.

    Every entry's declared size and ratio is checked first, also of the entries
    not asked for. Raises :class:`ExportError` with one line naming the entry.
    """
    wanted = set(names)
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as archive:
            infos = archive.infolist()
            _check(infos, limits)
            out = {}
            for info in infos:
                if info.filename in wanted:
                    try:
                        out[info.filename] = _inflate(archive, info, limits)
                    except _BROKEN as error:
                        raise ExportError(f"zip entry {_name(info)} cannot be inflated "
                                          f"({_reason(error)})") from None
            return out
    except _BROKEN as error:
        raise ExportError(f"not a readable zip package ({_reason(error)})") from None


def _reason(error: Exception) -> str:
    text = " ".join(str(error).split()) or type(error).__name__
    return text if len(text) <= 120 else text[:117] + "..."


__all__ = ["ZIP_LIMITS", "ZipLimits", "read_entries"]
