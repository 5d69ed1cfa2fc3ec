"""Atomic file writes, npz files with a JSON header, and JSON files of a kind and version, for
every file format of the project (their schemas are in the modules of the formats)."""

from __future__ import annotations

import json
import os
import tempfile
import zipfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import IO, Any

import numpy as np
from numpy.typing import NDArray

from skills.errors import FileFormatError
from skills.schema import validate, versioned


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


def read_json(path: str | os.PathLike[str], supported: int, kind: str) -> dict[str, Any]:
    """A JSON file's object, checked to be of ``kind`` and version ``supported`` (its other
    fields are the caller's to check).

    Raises:
        FileFormatError: the file cannot be read, is not a JSON object, or is of another kind
            or version (the message names the file and the field).
    """
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise FileFormatError(f"{path}: cannot read it as JSON ({exc})") from exc
    validate(versioned(kind, supported), data, path, FileFormatError)
    return data


def write_npz(
    path: str | os.PathLike[str], header: Mapping[str, Any], arrays: Mapping[str, NDArray[Any]]
) -> Path:
    """Write ``arrays`` and a JSON ``header`` (the 0-d string array ``header``) atomically."""
    payload = {"header": np.array(json.dumps(dict(header))), **arrays}
    return atomic_write(path, lambda handle: np.savez(handle, **payload))


def read_npz(path: str | os.PathLike[str], kind: str) -> dict[str, NDArray[Any]]:
    """All arrays of an npz file, or :class:`FileFormatError` if it is not one.

    Args:
        path: the file.
        kind: the file kind expected, for the message.
    """
    try:
        archive = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise FileFormatError(
            f"{path}: unreadable as npz ({exc}); expected a {kind!r} file"
        ) from exc
    if not isinstance(archive, np.lib.npyio.NpzFile):
        raise FileFormatError(f"{path}: not an npz archive (expected a {kind!r} file)")
    try:
        with archive:
            return {name: archive[name] for name in archive.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise FileFormatError(
            f"{path}: corrupt npz archive ({exc}); expected a {kind!r} file"
        ) from exc


def read_header(arrays: Mapping[str, NDArray[Any]], path: str | os.PathLike[str]) -> dict[str, Any]:
    """The JSON header stored as the 0-d string array ``header`` of an npz file.

    Raises:
        FileFormatError: if it is missing, not a string or not a JSON object.
    """
    if "header" not in arrays:
        raise FileFormatError(f"{path}: missing array 'header' (expected a JSON object string)")
    raw = arrays["header"]
    if raw.shape != () or raw.dtype.kind != "U":
        raise FileFormatError(f"{path}: array 'header' is not a string (expected a JSON object)")
    try:
        header = json.loads(str(raw))
    except json.JSONDecodeError as exc:
        raise FileFormatError(f"{path}: field 'header' is not valid JSON ({exc})") from exc
    if not isinstance(header, dict):
        raise FileFormatError(
            f"{path}: field 'header' is {type(header).__name__}, expected a JSON object"
        )
    return header
