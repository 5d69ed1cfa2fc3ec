"""skills.arguments: the argparse validators, and skills.cli's one-line errors and safe writes."""

from __future__ import annotations

import argparse
import zipfile
from pathlib import Path

import pytest

from skills import cli
from skills.arguments import (
    SEED_MAX,
    WRITE_CHECK_PREFIX,
    check_value,
    check_writable_folder,
    existing_file,
    finite_float,
    float_list,
    integer,
    loadable,
    name_list,
    output_file,
    output_folder,
    seed_integer,
    zip_archive,
)
from skills.cli import CommandError, CommandFailedError, make_parser, write_output

Refused = argparse.ArgumentTypeError


def _read_only(*args: object, dir: Path, **kwargs: object) -> None:
    """Stands in for ``tempfile.NamedTemporaryFile`` in a folder that refuses new files (the
    permission bits alone do not, for root)."""
    raise PermissionError(13, "Permission denied", str(Path(dir) / f"{WRITE_CHECK_PREFIX}x"))


def test_finite_float_refuses_nan_infinity_words_and_values_out_of_range() -> None:
    offset = finite_float(0.0, unit="m")
    assert offset("0.16") == 0.16 and offset("0") == 0.0
    for text in ("nan", "inf", "-inf", "-0.1", "x", ""):
        with pytest.raises(Refused, match=rf"expected a finite number >= 0 \(m\), got '{text}'"):
            offset(text)
    step = finite_float(0.0, 1.0, low_open=True)
    assert step("1") == 1.0
    with pytest.raises(Refused, match=r"in \(0, 1\], got '0'"):
        step("0")
    assert finite_float()("-3.5") == -3.5


def test_integers_are_whole_numbers_in_their_range() -> None:
    blocks = integer(1, 4)
    assert blocks("4") == 4
    for text in ("0", "5", "2.0", "1e1", "two"):
        with pytest.raises(Refused, match=rf"expected an integer from 1 to 4, got '{text}'"):
            blocks(text)
    with pytest.raises(Refused, match=r"expected an integer >= 1, got '0'"):
        integer(1)("0")
    assert seed_integer()(str(SEED_MAX)) == SEED_MAX
    with pytest.raises(Refused, match=rf"from 0 to {SEED_MAX}"):
        seed_integer()(str(SEED_MAX + 1))


def test_float_lists_have_their_count_and_finite_members() -> None:
    bias = float_list(3, names="X,Y,Z", unit="m")
    assert bias("0.04,-0.032,0") == (0.04, -0.032, 0.0)
    for text in ("1,2", "1,2,3,4", "0,0,nan", "a,b,c", ""):
        with pytest.raises(Refused, match=r"expected 3 comma-separated finite numbers X,Y,Z \(m\)"):
            bias(text)
    sigmas = float_list(low=0.0, low_open=True)
    assert sigmas("1,5,20") == (1.0, 5.0, 20.0)
    with pytest.raises(Refused, match=r"one or more comma-separated finite numbers, each > 0"):
        sigmas("1,0")


def test_name_lists_name_the_unknown_and_the_accepted() -> None:
    robots = name_list(("iiwa14", "iiwa7"), "robot")
    assert robots(" iiwa7, iiwa14 ,") == ["iiwa7", "iiwa14"]
    with pytest.raises(Refused, match=r"unknown robot 'ur5', 'ur10'; accepted: iiwa14, iiwa7"):
        robots("ur5,iiwa7,ur10")
    with pytest.raises(Refused, match=r"expected one or more comma-separated robot names"):
        robots(" , ")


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
    with pytest.raises(Refused, match=r"cannot write into the folder .*plain.txt/sub: Not a dir"):
        output_file()(str(plain / "sub" / "out.json"))
    with pytest.raises(Refused, match=r"output folder .*plain.txt is not a folder"):
        output_folder()(str(plain))
    assert output_folder()(str(tmp_path / "made")) == tmp_path / "made"
    assert not any(p.name.startswith(WRITE_CHECK_PREFIX) for p in tmp_path.rglob("*"))


def test_a_read_only_folder_is_refused(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr("tempfile.NamedTemporaryFile", _read_only)
    with pytest.raises(Refused, match=r"folder .*: Permission denied; expected a writable folder$"):
        check_writable_folder(tmp_path)


def test_check_value_refuses_like_an_argument(tmp_path: Path) -> None:
    assert check_value("--episodes", integer(1), "3") == 3
    with pytest.raises(CommandError, match=r"^argument --out: output file .* is a folder"):
        check_value("--out", output_file(), str(tmp_path))


def test_the_parser_reports_one_line_and_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    parser = make_parser("scripts.demo", "Do a thing.")
    parser.add_argument("--offset", type=finite_float(0.0, unit="m"), default=0.0)
    with pytest.raises(SystemExit) as stopped:
        parser.parse_args(["--offset", "nan"])
    assert stopped.value.code == cli.EXIT_USAGE
    assert capsys.readouterr().err == (
        "error: argument --offset: expected a finite number >= 0 (m), got 'nan' "
        "(see python -m scripts.demo --help)\n"
    )
    assert parser.parse_args(["--offset", "0.5"]).offset == 0.5


def test_a_message_of_several_lines_is_reported_as_one(capsys: pytest.CaptureFixture[str]) -> None:
    def main(argv: list[str] | None) -> None:
        raise CommandError("while parsing\n  in 'x.yaml', line 1\n\n    ^\nexpected ']'")

    assert cli.run_main(main, []) == cli.EXIT_USAGE
    assert capsys.readouterr().err == "error: while parsing in 'x.yaml', line 1 ^ expected ']'\n"


def test_write_output_keeps_the_result_when_the_path_fails(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    assert write_output(tmp_path / "ok.json", "{}\n").read_text() == "{}\n"
    fallback = tmp_path / "fallback"
    fallback.mkdir()
    monkeypatch.setattr("tempfile.tempdir", str(fallback))
    plain = tmp_path / "plain.txt"
    plain.write_text("x")
    with pytest.raises(CommandFailedError, match=r"cannot write .*plain.txt/out.json") as failed:
        write_output(plain / "out.json", '{"result": 1}\n')
    (saved,) = fallback.iterdir()
    assert saved.name.startswith("out.") and saved.suffix == ".json"
    assert saved.read_text() == '{"result": 1}\n'
    assert str(saved) in str(failed.value)
    assert failed.value.exit_status == cli.EXIT_FAILED
