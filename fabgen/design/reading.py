"""Reading design inputs: bounded, regular files only, and YAML without its traps.

Every file a design reads (the YAML, its trajectory CSVs, a material table) is
read here. Each must be a regular file (``/dev/zero``, a FIFO or a folder is
refused at once, without blocking) no larger than its cap in
:data:`~fabgen.design.records.LIMITS`, and UTF-8 text. An input that cannot be
read becomes a :class:`~fabgen.errors.DesignError` (exit 2), never an
``OSError``.

The YAML is read with libyaml when it is there (measured here: PyYAML's own
parser takes 5.2 s for 0.5 MB of dense flow tokens, libyaml 1.2 s for 1.1 MB;
the 256 kB cap then costs at most about 1 s, two passes included) and:

- **no aliases** (``*name``): a design is short and needs none, and aliases are
  how a 600-byte "billion laughs" document expands to gigabytes;
- nesting at most :attr:`Limits.yaml_depth` deep, checked on the parser's event
  stream (which is iterative) before anything recursive runs;
- **no duplicate keys** (PyYAML keeps the last silently);
- integers of at most 1000 digits (Python refuses to convert more than 4300);
- ``1e-3`` is a number, as in YAML 1.2 (PyYAML's YAML 1.1 wants ``1.0e-3``).

Paths in messages keep their last 160 characters: they are where the file is,
not a value to quote.
"""

from __future__ import annotations

import functools
import os
import re
import stat
from pathlib import Path
from typing import Any

from ..errors import DesignError
from .fields import key_text
from .records import LIMITS

_KINDS = ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a device"),
          (stat.S_ISBLK, "a device"), (stat.S_ISSOCK, "a socket"))


def path_text(path: Path) -> str:
    """A path for a message: on one line, its end kept when it is very long."""
    text = str(path)
    if not text.isprintable():
        text = repr(text)[1:-1]
    return text if len(text) <= 160 else f"…{text[-159:]}"


def _kind(mode: int) -> str:
    return next((what for test, what in _KINDS if test(mode)), "not a regular file")


def read_text(path: Path, where: str, limit: int, missing: str = "") -> str:
    """The UTF-8 text of regular file ``path``, at most ``limit`` bytes.

    ``missing`` is added to the message when the file does not exist.
    """
    shown = path_text(path)
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise DesignError(where, f"file not found: {shown}{missing}") from None
    except (OSError, ValueError) as error:  # ValueError: a NUL byte in the path
        raise DesignError(where, f"cannot read {shown}: {_reason(error)}") from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise DesignError(where, f"cannot read {shown}: {_kind(info.st_mode)}, not a regular file")
        if info.st_size > limit:
            raise DesignError(where, f"{shown} has {info.st_size} bytes, more than the {limit} a "
                                     "design input may have")
        data = _read_at_most(fd, limit + 1)
    except OSError as error:
        raise DesignError(where, f"cannot read {shown}: {_reason(error)}") from None
    finally:
        os.close(fd)
    if len(data) > limit:  # it grew after fstat
        raise DesignError(where, f"{shown} has more than the {limit} bytes a design input may have")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as error:
        raise DesignError(where, f"{shown} is not UTF-8 text (byte {error.start})") from None


def _read_at_most(fd: int, count: int) -> bytes:
    chunks, total = [], 0
    while total < count:
        chunk = os.read(fd, min(1 << 20, count - total))
        if not chunk:
            break
        chunks.append(chunk)
        total += len(chunk)
    return b"".join(chunks)


def _reason(error: Exception) -> str:
    return getattr(error, "strerror", None) or str(error)[: LIMITS.quoted_chars]


# ---------------------------------------------------------------- YAML

_FLOAT_12 = re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$")


@functools.lru_cache(maxsize=1)
def _loader():
    import yaml  # deferred: only a design needs it

    base = getattr(yaml, "CSafeLoader", yaml.SafeLoader)

    class DesignLoader(base):  # type: ignore[misc, valid-type]
        """SafeLoader that refuses duplicate keys and reads ``1e-3`` as a number."""

        def construct_mapping(self, node, deep=False):
            first_line: dict[Any, int] = {}
            for key_node, _ in node.value:
                if not isinstance(key_node, yaml.ScalarNode) or key_node.tag.endswith(":merge"):
                    continue
                key = self.construct_object(key_node)
                line = key_node.start_mark.line + 1
                if key in first_line:
                    raise DesignError("", (f"{self.source} line {line}: duplicate key "
                                           f"{key_text(key)} (first at line {first_line[key]})"))
                first_line[key] = line
            return super().construct_mapping(node, deep)

        def construct_yaml_int(self, node):
            if len(node.value) > LIMITS.int_digits:  # Python refuses to convert more than 4300
                raise DesignError("", (f"{self.source} line {node.start_mark.line + 1}: a number "
                                       f"of {len(node.value)} digits, longer than any field takes"))
            return super().construct_yaml_int(node)

    DesignLoader.add_constructor("tag:yaml.org,2002:int", DesignLoader.construct_yaml_int)
    DesignLoader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_12, list("-+0123456789."))
    return yaml, DesignLoader


def load_yaml(text: str, source: str) -> Any:
    """The data of a design file's text (``source`` names it in messages)."""
    yaml, loader = _loader()
    try:
        _check_events(yaml, loader, text, source)
        document = loader(text)
        document.source = source
        try:
            return document.get_single_data()
        finally:
            document.dispose()
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        at = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = str(getattr(error, "problem", None) or "")[: 2 * LIMITS.quoted_chars]
        raise DesignError("", f"{source}: not valid YAML{at}{': ' + problem if problem else ''}") from None
    except (ValueError, OverflowError) as error:  # e.g. a date like 2001-13-45
        raise DesignError("", f"{source}: a value cannot be read: {str(error)[: LIMITS.quoted_chars]}") from None


def _check_events(yaml, loader, text: str, source: str) -> None:
    """Refuse aliases and deep nesting from the event stream, before any recursion."""
    depth = 0
    for event in yaml.parse(text, Loader=loader):
        if isinstance(event, yaml.AliasEvent):
            raise DesignError("", (f"{source} line {event.start_mark.line + 1}: YAML aliases "
                                   f"(*{str(event.anchor)[: LIMITS.quoted_chars]}) are not allowed "
                                   "in a design file; write the values out"))
        if isinstance(event, yaml.CollectionStartEvent):
            depth += 1
            if depth > LIMITS.yaml_depth:
                raise DesignError("", (f"{source} line {event.start_mark.line + 1}: nested more "
                                       f"than {LIMITS.yaml_depth} levels deep"))
        elif isinstance(event, yaml.CollectionEndEvent):
            depth -= 1
