"""JSON-lines journals: appended lines read back; a garbage line in the middle is an error that
names the file and the line; an unfinished last line is dropped with a warning."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from hybrid_env.execution import JournalError, append_json_line, read_json_lines


def _journal(tmp_path: Path, *lines: bytes) -> Path:
    path = tmp_path / "out.episodes.jsonl"
    path.write_bytes(b"".join(lines))
    return path


def test_appended_lines_read_back_with_their_numbers(tmp_path: Path) -> None:
    path = tmp_path / "out.episodes.jsonl"
    with path.open("a", encoding="utf-8") as handle:
        append_json_line(handle, {"seed": 0})
        handle.write("\n")  # a blank line is skipped, and still counts
        append_json_line(handle, {"seed": np.int64(1)}, default=lambda v: v.item())
    assert read_json_lines(path) == [(1, {"seed": 0}), (3, {"seed": 1})]
    assert read_json_lines(tmp_path / "none.jsonl") == []


@pytest.mark.parametrize("garbage", [b"{not json\n", b"\xff\xfe\n", b'{"seed": 1\n'])
def test_a_garbage_line_in_the_middle_names_the_file_and_the_line(
    tmp_path: Path, garbage: bytes
) -> None:
    path = _journal(tmp_path, b'{"seed": 0}\n', garbage, b'{"seed": 2}\n')
    with pytest.raises(JournalError, match=rf"^{path}, line 2: not (a JSON record|UTF-8)"):
        read_json_lines(path)
    assert path.read_bytes().endswith(b'{"seed": 2}\n')  # nothing is cut


def test_a_complete_garbage_last_line_is_an_error_too(tmp_path: Path) -> None:
    path = _journal(tmp_path, b'{"seed": 0}\n', b"garbage\n")
    with pytest.raises(JournalError, match="line 2"):
        read_json_lines(path)


def test_an_unfinished_last_line_is_dropped_with_a_warning_and_cut_off(tmp_path: Path) -> None:
    whole = json.dumps({"seed": 0}).encode() + b"\n"
    path = _journal(tmp_path, whole, b'{"seed": 1, "succ')
    with pytest.warns(UserWarning, match=r"line 2: dropped an unfinished last line \(17 bytes"):
        assert read_json_lines(path) == [(1, {"seed": 0})]
    assert path.read_bytes() == whole
    with path.open("a", encoding="utf-8") as handle:
        append_json_line(handle, {"seed": 1})
    assert [value for _, value in read_json_lines(path)] == [{"seed": 0}, {"seed": 1}]
