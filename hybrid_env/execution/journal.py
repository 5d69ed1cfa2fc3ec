"""JSON-lines journals: one record per line, appended and synced as each episode finishes.

A run appends each finished episode's record as one line, flushed and synced to disk before
the next result is looked at (:func:`append_json_line`), so a killed run loses at most the
episode whose line it was writing. Reading (:func:`read_json_lines`):

- an unfinished last line (no newline: a run killed while writing it) is dropped with a
  ``UserWarning`` and cut off the file, so that the next
  append starts on a fresh line; its episode runs again;
- any other line that is not JSON is a :class:`~hybrid_env.execution.errors.JournalError` that
  names the file and the line: a journal damaged in the middle is not guessed at.
"""

from __future__ import annotations

import json
import os
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any

from hybrid_env.execution.errors import JournalError


def read_json_lines(path: Path) -> list[tuple[int, Any]]:
    """The records of the journal ``path`` (none if it does not exist), with their line numbers.

    Args:
        path: the journal.

    Returns:
        ``(line number, value)`` per non-blank complete line, numbered from 1.

    Raises:
        JournalError: a complete line that is not UTF-8 JSON.
    """
    if not path.exists():
        return []
    data = path.read_bytes()
    complete = data.rfind(b"\n") + 1
    lines = data[:complete].split(b"\n")[:-1]
    if complete < len(data):
        warnings.warn(
            f"{path}, line {len(lines) + 1}: dropped an unfinished last line "
            f"({len(data) - complete} bytes, a run killed while writing it); its episode runs "
            f"again",
            stacklevel=2,
        )
        os.truncate(path, complete)
    records = []
    for number, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        try:
            records.append((number, json.loads(line.decode("utf-8"))))
        except UnicodeDecodeError as exc:
            raise JournalError(f"{path}, line {number}: not UTF-8 text ({exc.reason})") from exc
        except json.JSONDecodeError as exc:
            raise JournalError(
                f"{path}, line {number}: not a JSON record ({exc.msg} at column {exc.colno}); "
                f"remove the line or give another output"
            ) from exc
    return records


def append_json_line(
    handle: IO[str], value: Any, default: Callable[[Any], Any] | None = None
) -> None:
    """Append ``value`` as one JSON line to the journal open (``"a"``) in ``handle``, flushed
    and synced to disk.

    Args:
        handle: the journal, open for appending text.
        value: the record.
        default: turns what JSON does not know (e.g. numpy numbers) into what it knows.
    """
    handle.write(json.dumps(value, default=default) + "\n")
    handle.flush()
    os.fsync(handle.fileno())
