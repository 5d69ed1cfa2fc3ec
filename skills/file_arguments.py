"""The ``argparse`` ``type=`` validators of files: inputs of a kind, and outputs checked by
creating them.

- inputs: :func:`existing_file` (of a kind: its suffix), :func:`zip_archive` (a complete zip
  with the members a format needs), :func:`loadable` (whatever a loader accepts);
- outputs: :func:`output_file` and :func:`output_folder`, checked by creating them (the parent
  folders and a temporary file, removed again), so that a run never ends on an output it
  cannot write; :func:`check_writable_folder` for output folders known only after parsing
  (e.g. from a config file).

The messages show a path as given (unquoted) and say what is accepted; see
:mod:`skills.arguments` for how a command reports them. Generic: nothing here knows a file
format.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import zipfile
from collections.abc import Callable, Sequence
from pathlib import Path

from skills.arguments import Parse

WRITE_CHECK_PREFIX = ".write-check-"
"""Name prefix of the temporary file that probes whether a folder is writable."""


def _show(text: str) -> str:
    """A path as the messages show it: as given, or ``''`` when empty."""
    return text or "''"


def _a_file(suffixes: Sequence[str]) -> str:
    """``"a .yaml or .yml file"``, or ``"a file"`` without suffixes, for the messages."""
    return f"a {' or '.join(suffixes)} file" if suffixes else "a file"


def existing_file(*suffixes: str, what: str = "file", writable: bool = False) -> Parse[Path]:
    """An existing, readable file whose name ends in one of ``suffixes`` (any if none).

    Args:
        suffixes: the accepted suffixes, e.g. ``".yaml", ".yml"`` (compared case-insensitively).
        what: what the file is, e.g. ``"demonstration"``, for the message.
        writable: the file is to be replaced (atomically) too: its folder must be writable
            (see :func:`check_writable_folder`).

    Returns:
        The ``type=`` function, returning a :class:`~pathlib.Path`; its message reads e.g.
        ``demonstration file 'a.npz' does not exist; expected an existing .npz file``.
    """
    expected = f"expected an existing {_a_file(suffixes)[2:]}"

    def parse(text: str) -> Path:
        path = Path(text)
        if suffixes and path.suffix.lower() not in suffixes:
            raise argparse.ArgumentTypeError(f"{what} {_show(text)} is not {_a_file(suffixes)}")
        if not path.exists():
            raise argparse.ArgumentTypeError(f"{what} {_show(text)} does not exist; {expected}")
        if not path.is_file():
            raise argparse.ArgumentTypeError(f"{what} {_show(text)} is not a file; {expected}")
        try:
            with path.open("rb"):
                pass
        except OSError as exc:
            raise argparse.ArgumentTypeError(
                f"{what} {_show(text)} cannot be read ({exc.strerror}); {expected}"
            ) from exc
        if writable:
            check_writable_folder(path.parent)
        return path

    return parse


def zip_archive(*members: str, what: str = "file", suffix: str = ".zip") -> Parse[Path]:
    """An existing zip archive, complete (every member's checksum holds), holding ``members``.

    A truncated or overwritten archive is refused here, before anything is imported to load it.

    Returns:
        The ``type=`` function, returning a :class:`~pathlib.Path`.
    """
    exists = existing_file(suffix, what=what)

    def parse(text: str) -> Path:
        path = exists(text)
        try:
            with zipfile.ZipFile(path) as archive:
                broken = archive.testzip()
                names = set(archive.namelist())
        except (zipfile.BadZipFile, OSError, EOFError) as exc:
            raise argparse.ArgumentTypeError(
                f"{what} {_show(text)} is not a readable zip archive ({exc})"
            ) from exc
        if broken is not None:
            raise argparse.ArgumentTypeError(f"{what} {_show(text)} is corrupt: member {broken!r}")
        missing = [member for member in members if member not in names]
        if missing:
            raise argparse.ArgumentTypeError(f"{what} {_show(text)} lacks the members {missing}")
        return path

    return parse


def loadable(parse: Parse[Path], load: Callable[[Path], object], what: str = "file") -> Parse[Path]:
    """``parse``'s path, then checked by loading it with ``load``.

    Whatever ``load`` raises means the file cannot be used: its message becomes the argument's,
    e.g. ``checkpoint 'p.zip' cannot be loaded: CheckpointError: ...`` (an
    ``ArgumentTypeError`` of ``load`` is passed on as it is).

    Returns:
        The ``type=`` function, returning the path (the loaded object is dropped).
    """

    def check(text: str) -> Path:
        path = parse(text)
        try:
            load(path)
        except argparse.ArgumentTypeError:
            raise
        except Exception as exc:  # any failure to load is the file's, reported as its refusal
            raise argparse.ArgumentTypeError(
                f"{what} {_show(text)} cannot be loaded: {type(exc).__name__}: {exc}"
            ) from exc
        return path

    return check


def check_writable_folder(folder: str | os.PathLike[str], *, create: bool = True) -> Path:
    """Create ``folder`` (and its parents) and a temporary file in it, then remove the file.

    Args:
        folder: the folder to write into.
        create: False: create nothing but the temporary file, in the nearest folder of
            ``folder`` and its parents that exists (for a command whose output folder must not
            appear before its own later checks pass).

    Returns:
        The folder.

    Raises:
        argparse.ArgumentTypeError: it cannot be created or written into (a file in the way, a
            read-only file system or folder, no permission); the message names it and why.
    """
    path = Path(folder)
    existing = next((p for p in (path, *path.parents) if p.exists() or p.is_symlink()), path)
    if existing.exists() and not existing.is_dir():
        raise argparse.ArgumentTypeError(
            f"cannot write into the folder {path}: {existing} is a file, not a folder; "
            "expected a writable folder"
        )
    probed = path if create else existing
    try:
        probed.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=probed, prefix=WRITE_CHECK_PREFIX):
            pass
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        culprit = Path(exc.filename) if exc.filename else probed
        probe = culprit.name.startswith(WRITE_CHECK_PREFIX)
        where = "" if probe or culprit == path else f" ({culprit})"
        raise argparse.ArgumentTypeError(
            f"cannot write into the folder {path}: {reason}{where}; expected a writable folder"
        ) from exc
    return path


def output_file(*suffixes: str, what: str = "output file") -> Parse[Path]:
    """A file to write: not a folder, named with one of ``suffixes``, in a writable folder.

    The folder is checked by creating it and a temporary file in it (see
    :func:`check_writable_folder`).

    Returns:
        The ``type=`` function, returning a :class:`~pathlib.Path`.
    """

    def parse(text: str) -> Path:
        path = Path(text)
        if not text or path.is_dir():
            raise argparse.ArgumentTypeError(
                f"{what} {_show(text)} is a folder; expected the path of {_a_file(suffixes)}"
            )
        if suffixes and path.suffix.lower() not in suffixes:
            raise argparse.ArgumentTypeError(f"{what} {_show(text)} is not {_a_file(suffixes)}")
        check_writable_folder(path.parent)
        return path

    return parse


def output_folder(what: str = "output folder") -> Parse[Path]:
    """A folder to write into: created if missing, checked by writing a temporary file in it.

    Returns:
        The ``type=`` function, returning a :class:`~pathlib.Path`.
    """

    def parse(text: str) -> Path:
        path = Path(text)
        if not text or (path.exists() and not path.is_dir()):
            raise argparse.ArgumentTypeError(f"{what} {_show(text)} is not a folder")
        return check_writable_folder(path)

    return parse
