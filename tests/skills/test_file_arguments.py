"""skills.file_arguments: input files of a kind, and outputs checked by creating them."""

from __future__ import annotations

import argparse
import zipfile
from pathlib import Path

import pytest

from skills.file_arguments import (
    WRITE_CHECK_PREFIX,
    check_writable_folder,
    existing_file,
    loadable,
    output_file,
    output_folder,
    zip_archive,
)

Refused = argparse.ArgumentTypeError


def _read_only(*args: object, dir: Path, **kwargs: object) -> None:
    """Stands in for ``tempfile.NamedTemporaryFile`` in a folder that refuses new files (the
    permission bits alone do not, for root)."""
    raise PermissionError(13, "Permission denied", str(Path(dir) / f"{WRITE_CHECK_PREFIX}x"))


def test_existing_files_have_their_kind_and_exist(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    config = tmp_path / "a.yaml"
    config.write_text("x: 1\n")
    parse = existing_file(".yaml", ".yml", what="config")
    assert parse(str(config)) == config
    with pytest.raises(Refused, match=r"config .*b.yaml does not exist; expected an existing"):
        parse(str(tmp_path / "b.yaml"))
    with pytest.raises(Refused, match=r"a.txt is not a .yaml or .yml file"):
        parse(str(tmp_path / "a.txt"))
    (tmp_path / "folder.yaml").mkdir()
    with pytest.raises(Refused, match=r"folder.yaml is not a file"):
        parse(str(tmp_path / "folder.yaml"))
    assert existing_file(writable=True)(str(config)) == config
    monkeypatch.setattr("tempfile.NamedTemporaryFile", _read_only)
    with pytest.raises(Refused, match=r"cannot write into the folder .*: Permission denied"):
        existing_file(writable=True)(str(config))


def test_zip_archives_are_complete_and_hold_their_members(tmp_path: Path) -> None:
    good = tmp_path / "good.zip"
    with zipfile.ZipFile(good, "w") as archive:
        archive.writestr("data", "{}" * 1000)
        archive.writestr("policy.pth", b"w" * 1000)
    parse = zip_archive("data", "policy.pth", what="checkpoint")
    assert parse(str(good)) == good
    (tmp_path / "junk.zip").write_bytes(b"junk" * 100)
    with pytest.raises(Refused, match=r"checkpoint .*junk.zip is not a readable zip archive"):
        parse(str(tmp_path / "junk.zip"))
    with pytest.raises(Refused, match=r"lacks the members \['other'\]"):
        zip_archive("data", "other")(str(good))
    flipped = bytearray(good.read_bytes())
    flipped[flipped.index(b"w" * 100)] ^= 0xFF  # one byte of a member's data
    (tmp_path / "flipped.zip").write_bytes(bytes(flipped))
    with pytest.raises(Refused, match=r"flipped.zip (is corrupt: member 'policy.pth'|is not a)"):
        parse(str(tmp_path / "flipped.zip"))


def test_loadable_reports_what_the_loader_raised(tmp_path: Path) -> None:
    path = tmp_path / "a.json"
    path.write_text("[]")

    def load(file: Path) -> None:
        raise ValueError(f"{file.name} holds a list")

    with pytest.raises(Refused, match=r"curve .*a.json cannot be loaded: ValueError: a.json holds"):
        loadable(existing_file(".json"), load, "curve")(str(path))
    assert loadable(existing_file(".json"), lambda file: None)(str(path)) == path


def test_outputs_are_checked_by_creating_them_and_leave_no_probe(tmp_path: Path) -> None:
    target = tmp_path / "new" / "deeper" / "out.json"
    assert output_file(".json")(str(target)) == target
    assert target.parent.is_dir() and list(target.parent.iterdir()) == []
    with pytest.raises(Refused, match=r"output file .* is a folder"):
        output_file(".json")(str(tmp_path / "new"))
    with pytest.raises(Refused, match=r"out.csv is not a .json file"):
        output_file(".json")(str(tmp_path / "out.csv"))
    plain = tmp_path / "plain.txt"
    plain.write_text("x")
    with pytest.raises(Refused, match=r"folder .*plain.txt/sub: .*plain.txt is a file, not a"):
        output_file()(str(plain / "sub" / "out.json"))
    with pytest.raises(Refused, match=r"output folder .*plain.txt is not a folder"):
        output_folder()(str(plain))
    assert output_folder()(str(tmp_path / "made")) == tmp_path / "made"
    assert check_writable_folder(tmp_path / "not" / "yet", create=False) == tmp_path / "not" / "yet"
    assert not (tmp_path / "not").exists()
    with pytest.raises(Refused, match=r"plain.txt is a file, not a folder"):
        check_writable_folder(plain / "runs", create=False)
    assert not any(p.name.startswith(WRITE_CHECK_PREFIX) for p in tmp_path.rglob("*"))


def test_a_read_only_folder_is_refused(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr("tempfile.NamedTemporaryFile", _read_only)
    with pytest.raises(Refused, match=r"folder .*: Permission denied; expected a writable folder$"):
        check_writable_folder(tmp_path)
