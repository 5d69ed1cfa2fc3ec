"""Bad input to every command and env is refused up front: one line, the right exit, no traceback.

The table is :data:`benchmarks.bad_input.cases.CASES` (one row per case: target, arguments,
expected exit status or env error class, message pattern); each row is one test here, run in
this process through the command's ``main`` (see :mod:`benchmarks.bad_input.runner`). A new
command is covered by adding rows there.
"""

from __future__ import annotations

import argparse
import re
from collections.abc import Iterator
from pathlib import Path

import pytest

from benchmarks.bad_input.cases import CASES
from benchmarks.bad_input.cli import show_input
from benchmarks.bad_input.files import remove_scratch, scratch_files
from benchmarks.bad_input.runner import Case, problems, run_case

ROOT = Path(__file__).resolve().parents[2]
MIN_ROWS_PER_TARGET = 3
"""Every command and env has at least this many rows."""


def _case_id(case: Case) -> str:
    return f"{case.target.removeprefix('hybrid_env/')} {show_input(case)}"


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, str]]:
    folder = tmp_path_factory.mktemp("bad_input")
    yield scratch_files(folder)
    remove_scratch(folder)


@pytest.mark.parametrize("case", CASES, ids=[_case_id(case) for case in CASES])
def test_bad_input_is_refused_with_one_line(
    case: Case, files: dict[str, str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(files["tmp"])
    outcome = run_case(case, files)
    assert not problems(case, outcome), problems(case, outcome)


def _commands() -> set[str]:
    """Every command: the modules with a ``main`` in scripts/ and benchmarks/, and the packages
    run with ``python -m``."""
    found = set()
    for package in ("scripts", "benchmarks"):
        for path in (ROOT / package).glob("[!_]*.py"):
            found.add(f"{package}.{path.stem}")
        for path in (ROOT / package).glob("*/__main__.py"):
            found.add(f"{package}.{path.parent.name}")
    return found


def test_the_table_covers_every_command_and_both_envs() -> None:
    counts: dict[str, int] = {}
    for case in CASES:
        counts[case.target] = counts.get(case.target, 0) + 1
    targets = {
        *_commands(),
        "hybrid_env/IiwaBlockAssembly-v0",
        "hybrid_env/IiwaBlockAssemblyOptions-v0",
    }
    thin = {target: counts.get(target, 0) for target in targets}
    thin = {target: n for target, n in thin.items() if n < MIN_ROWS_PER_TARGET}
    assert not thin, f"commands or envs with fewer than {MIN_ROWS_PER_TARGET} rows: {thin}"
    assert set(counts) <= targets, set(counts) - targets
    assert len(CASES) >= 100


def test_the_docs_page_shows_the_table() -> None:
    page = (ROOT / "docs" / "bad_input.md").read_text(encoding="utf-8")
    assert f"{len(CASES)} cases, {len(CASES)} refused as expected, 0 tracebacks." in page
    rows = [line for line in page.splitlines() if re.match(r"\| \d+ \|", line)]
    assert len(rows) == len(CASES)
    for row, case in zip(rows, CASES, strict=True):
        assert f"`{case.target.removeprefix('hybrid_env/')}`" in row, (row, case)


@pytest.mark.slow
def test_a_good_checkpoint_passes_the_checkpoint_arguments() -> None:
    from benchmarks.bad_input.files import POLICY
    from hybrid_env.training.checkpoints import policy_checkpoint
    from hybrid_env.training.config import LOW_LEVEL_ENV, OPTIONS_ENV

    assert policy_checkpoint()(str(POLICY)) == str(POLICY)
    assert policy_checkpoint(OPTIONS_ENV)(str(POLICY)) == str(POLICY)
    with pytest.raises(argparse.ArgumentTypeError, match=rf"expected one of {LOW_LEVEL_ENV}"):
        policy_checkpoint(LOW_LEVEL_ENV)(str(POLICY))
