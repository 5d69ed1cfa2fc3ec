"""Atomic file writes and versioned-header validation shared by every skill file format."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import IO, Any

from skills.errors import FileFormatError


def _umask() -> int:
    """The process's file-creation mask (read by setting and restoring it)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def atomic_write(path: str | os.PathLike[str], write: Callable[[IO[bytes]], None]) -> Path:
    """Write a file atomically: ``write`` fills a temporary file that then replaces ``path``.

    If ``write`` raises, the temporary file is removed and an existing ``path`` is untouched.

    Args:
        path: destination file; its folder is created if missing.
        write: called with a binary file object opened in the destination folder.

    Returns:
        The destination path.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        os.fchmod(fd, 0o666 & ~_umask())
        with os.fdopen(fd, "wb") as handle:
            write(handle)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp_name, target)
    except BaseException:
        Path(tmp_name).unlink(missing_ok=True)
        raise
    return target


def atomic_write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically; see :func:`atomic_write`."""
    return atomic_write(path, lambda handle: handle.write(text.encode("utf-8")))


def require_field(
    header: Mapping[str, Any], field: str, path: str | os.PathLike[str], expected: str
) -> Any:
    """Return ``header[field]``, else raise :class:`FileFormatError` (file, field, expected)."""
    if not isinstance(header, Mapping) or field not in header:
        raise FileFormatError(f"{path}: missing field {field!r} (expected {expected})")
    return header[field]


def check_version(
    header: Mapping[str, Any], path: str | os.PathLike[str], supported: int, kind: str
) -> None:
    """Check the ``version`` field of a file header.

    Args:
        header: the parsed header.
        path: the file, for the message.
        supported: the version this code reads.
        kind: the file kind (e.g. ``"dmp"``), compared with the header's ``kind`` field.
    """
    found_kind = require_field(header, "kind", path, repr(kind))
    if found_kind != kind:
        raise FileFormatError(f"{path}: field 'kind' is {found_kind!r}, expected {kind!r}")
    version = require_field(header, "version", path, str(supported))
    if version != supported:
        raise FileFormatError(f"{path}: field 'version' is {version!r}, expected {supported}")
