"""skills.cli: the parser factory, the main wrapper and every command's ``--help``."""

from __future__ import annotations

import importlib
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest

from hybrid_env.errors import UnknownRobotError
from optimisation.errors import ConfigValueError
from skills.arguments import finite_float
from skills.cli import (
    EXIT_FAILED,
    EXIT_OK,
    EXIT_USAGE,
    CommandError,
    CommandFailedError,
    library_errors,
    make_parser,
    run_main,
    write_output,
)
from skills.errors import FileFormatError, SkillsError

ROOT = Path(__file__).resolve().parents[2]
DOC = """Do a thing.

Longer text
    kept indented.
"""
COMMANDS = [
    *(f"scripts.{path.stem}" for path in sorted((ROOT / "scripts").glob("[!_]*.py"))),
    *(f"benchmarks.{path.stem}" for path in sorted((ROOT / "benchmarks").glob("[!_]*.py"))),
    "benchmarks.compare_strategies",
    "benchmarks.bad_input",
]


def test_the_parser_shows_the_module_and_its_docstring_and_the_defaults(
    capsys: pytest.CaptureFixture[str],
) -> None:
    parser = make_parser("scripts.demo", DOC)
    parser.add_argument("--count", type=int, default=3, help="how many")
    parser.add_argument("--name", help="a name (default: the robot's)")
    parser.add_argument("--quiet", action="store_true", help="print less")
    with pytest.raises(SystemExit) as stopped:
        parser.parse_args(["--help"])
    assert stopped.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: python -m scripts.demo [-h]")
    assert DOC in out  # the whole docstring, its line breaks kept
    assert "how many (default: 3)" in out
    assert "(default: None)" not in out and "(default: False)" not in out


def _raising(error: BaseException) -> Callable[[list[str] | None], int]:
    """A main that raises ``error``."""

    def main(argv: list[str] | None) -> int:
        raise error

    return main


@pytest.mark.parametrize(
    ("error", "status"),
    [
        (CommandError("no such configuration 'x'; valid names: a, b"), EXIT_USAGE),
        (CommandFailedError("planning failed: timeout"), EXIT_FAILED),
        (FileFormatError("f.npz: field 'version' must be 1"), EXIT_USAGE),
        (UnknownRobotError("unknown robot 'ur5'"), EXIT_USAGE),
        (ConfigValueError("c.yaml: 'sigma' must be > 0"), EXIT_USAGE),
    ],
)
def test_a_command_error_is_one_line_on_stderr_and_an_exit_status(
    error: Exception, status: int, capsys: pytest.CaptureFixture[str]
) -> None:
    assert run_main(_raising(error), []) == status
    captured = capsys.readouterr()
    assert captured.err == f"error: {error}\n" and captured.out == ""


def test_failures_other_errors_and_statuses(capsys: pytest.CaptureFixture[str]) -> None:
    assert run_main(_raising(OSError("disk full")), [], failures=(OSError,)) == EXIT_FAILED
    assert capsys.readouterr().err == "error: disk full\n"
    robot = UnknownRobotError("unknown robot 'ur5'")  # a library error, here a failed run
    assert run_main(_raising(robot), [], failures=(UnknownRobotError,)) == EXIT_FAILED
    assert capsys.readouterr().err == "error: unknown robot 'ur5'\n"
    with pytest.raises(OSError):
        run_main(_raising(OSError("disk full")), [])
    with pytest.raises(RuntimeError):
        run_main(_raising(RuntimeError("a bug")), [])
    with pytest.raises(SystemExit):
        run_main(_raising(SystemExit(2)), [])
    assert run_main(lambda argv: 3, []) == 3
    assert run_main(lambda argv: {"report": argv}, ["x"]) == EXIT_OK
    assert issubclass(CommandError, SkillsError)


def test_only_imported_libraries_are_caught(monkeypatch: pytest.MonkeyPatch) -> None:
    names = {error.__name__ for error in library_errors()}
    assert names == {"SkillsError", "HybridEnvError", "OptimisationError"}
    monkeypatch.delitem(sys.modules, "optimisation.errors")
    assert "OptimisationError" not in {error.__name__ for error in library_errors()}


def test_a_refused_grid_exits_2_with_one_line_and_no_traceback(tmp_path: Path) -> None:
    command = [sys.executable, "-m", "benchmarks.compare_strategies"]
    command += ["--json", str(tmp_path / "out.json"), "--robots", "ur5", "--no-progress"]
    done = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert done.returncode == EXIT_USAGE
    assert done.stderr == (
        "error: argument --robots: unknown robot 'ur5'; accepted: iiwa14, iiwa7 (comma-separated)"
        " (see python -m benchmarks.compare_strategies --help)\n"
    )
    assert not (tmp_path / "out.json").exists()


@pytest.mark.parametrize("module", COMMANDS)
def test_every_command_has_help(module: str, capsys: pytest.CaptureFixture[str]) -> None:
    main = importlib.import_module(module).main
    with pytest.raises(SystemExit) as stopped:
        main(["--help"])
    assert stopped.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith(f"usage: python -m {module} ")
    assert "options:" in out


def test_the_parser_reports_one_line_and_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    parser = make_parser("scripts.demo", "Do a thing.")
    parser.add_argument("--offset", type=finite_float(0.0, unit="m"), default=0.0)
    with pytest.raises(SystemExit) as stopped:
        parser.parse_args(["--offset", "nan"])
    assert stopped.value.code == EXIT_USAGE
    assert capsys.readouterr().err == (
        "error: argument --offset: expected a finite number >= 0 (m), got 'nan' "
        "(see python -m scripts.demo --help)\n"
    )
    assert parser.parse_args(["--offset", "0.5"]).offset == 0.5


def test_a_message_of_several_lines_is_reported_as_one(capsys: pytest.CaptureFixture[str]) -> None:
    def main(argv: list[str] | None) -> None:
        raise CommandError("while parsing\n  in 'x.yaml', line 1\n\n    ^\nexpected ']'")

    assert run_main(main, []) == EXIT_USAGE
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
    assert failed.value.exit_status == EXIT_FAILED
