"""JSON files of a kind and version: read_json's messages name the file, the field, the value and
what is accepted."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from skills.errors import FileFormatError
from skills.fileio import read_json


def _read(tmp_path: Path, text: str) -> str:
    path = tmp_path / "curve.json"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(FileFormatError) as raised:
        read_json(path, 1, "learning_curve")
    return str(raised.value).removeprefix(f"{path}: ")


def test_a_file_of_the_kind_and_version_is_returned_whole(tmp_path: Path) -> None:
    data = {"version": 1, "kind": "learning_curve", "points": [{"env_steps": 5}]}
    path = tmp_path / "curve.json"
    path.write_text(json.dumps(data), encoding="utf-8")
    assert read_json(path, 1, "learning_curve") == data


def test_another_kind_or_version_or_no_object_is_refused(tmp_path: Path) -> None:
    assert _read(tmp_path, '{"version": 1, "kind": "training_checkpoint"}') == (
        "field 'kind' is 'training_checkpoint', expected 'learning_curve'"
    )
    assert _read(tmp_path, '{"version": 2, "kind": "learning_curve"}') == (
        "field 'version' is 2, expected 1"
    )
    assert _read(tmp_path, '{"kind": "learning_curve"}') == ("missing field 'version' (expected 1)")
    assert _read(tmp_path, "[1, 2]") == (
        "the file must be a mapping with fields kind, version, got [1, 2]"
    )
    assert _read(tmp_path, "{").startswith("cannot read it as JSON (")
