"""The command line of the bad-input table (see :mod:`benchmarks.bad_input`)."""

from __future__ import annotations

import contextlib
import json
import sys
import tempfile
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from benchmarks.bad_input.cases import CASES
from benchmarks.bad_input.files import remove_scratch, scratch_files
from benchmarks.bad_input.runner import Case, Outcome, problems, run_case
from skills.cli import make_parser, write_output
from skills.file_arguments import output_file

PROG_MODULE = "benchmarks.bad_input"
"""The module ``python -m`` runs; its docstring is the help's description."""
SHOWN_PLACEHOLDERS: tuple[str, ...] = ("readonly", "tmp", "configs")
"""The scratch paths written back as ``{name}`` in the reported messages, in this order."""


def show_input(case: Case) -> str:
    """The case's input as the table shows it: the arguments, or the env's keyword arguments."""
    if case.is_env:
        return ", ".join(f"{name}={value!r}" for name, value in dict(case.args).items())
    return " ".join(arg if arg and " " not in arg else repr(arg) for arg in case.args)


def shown(text: str, files: Mapping[str, str]) -> str:
    """``text`` with the scratch paths written as their placeholders (``{tmp}``, ...)."""
    for name in SHOWN_PLACEHOLDERS:
        text = text.replace(files[name], f"{{{name}}}")
    return text


def record(case: Case, outcome: Outcome, files: Mapping[str, str]) -> dict[str, Any]:
    """The JSON record of one case and what it did."""
    found = problems(case, outcome)
    return {
        "target": case.target,
        "input": show_input(case),
        "kind": case.kind,
        "expected": case.expected,
        "status": outcome.status,
        "message": shown(outcome.stderr.strip(), files),
        "traceback": bool(outcome.traceback),
        "passed": not found,
        "problems": found,
    }


def run_table(cases: list[Case]) -> list[dict[str, Any]]:
    """Run every case in a fresh scratch folder (also the working directory); their records."""
    folder = Path(tempfile.mkdtemp(prefix="bad_input."))
    try:
        files = scratch_files(folder)
        with contextlib.chdir(folder):
            return [record(case, run_case(case, files), files) for case in cases]
    finally:
        remove_scratch(folder)


def _cell(text: str) -> str:
    """``text`` fit for a Markdown table cell."""
    return text.replace("|", "\\|").replace("\n", " ")


def markdown(document: Mapping[str, Any]) -> str:
    """The table of ``document`` (see :func:`main`) as the Markdown page ``docs/bad_input.md``."""
    rows = document["rows"]
    lines = [
        "# Bad input: every command and env, refused up front",
        "",
        f"{document['cases']} cases, {document['passed']} refused as expected, "
        f"{document['tracebacks']} tracebacks. Each command case runs the command's `main` with "
        "the input shown; it must exit with the status given and print exactly one line on "
        "stderr, `error: ...`, naming the argument, the value and what is accepted, before any "
        "work starts (exit 2: a rejected argument; 1: a file whose contents the command rejects "
        "on the way). Each env case calls `gymnasium.make(env_id, **kwargs)` and must raise the "
        "error class given. `{tmp}` is a scratch folder holding the garbage files "
        "(`benchmarks/bad_input/files.py`), `{readonly}` a folder that cannot be written into.",
        "",
        "The table is `benchmarks/bad_input/cases.py` (a new command is covered by adding rows); "
        "`tests/scripts/test_bad_input.py` asserts every row. Regenerate this page with "
        "`python -m benchmarks.bad_input --json outputs/bad_input.json --markdown "
        "docs/bad_input.md`.",
        "",
        "| # | command or env | input | what is wrong | exit / error | message |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for number, row in enumerate(rows, start=1):
        status = row["status"] if row["passed"] else f"{row['status']} (expected {row['expected']})"
        target = row["target"].removeprefix("hybrid_env/")
        lines.append(
            f"| {number} | `{target}` | `{_cell(row['input']) or ' '}` | {row['kind']} "
            f"| {status} | {_cell(row['message'])} |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    """Run the table, write the JSON (and the Markdown) report; 0 if every case passed."""
    parser = make_parser(PROG_MODULE, sys.modules[PROG_MODULE].__doc__)
    parser.add_argument(
        "--json", type=output_file(".json"), required=True, help="the JSON report file"
    )
    parser.add_argument(
        "--markdown", type=output_file(".md"), help="also write the table as Markdown here"
    )
    parser.add_argument("--quick", action="store_true", help="the first case of each target")
    args = parser.parse_args(argv)
    firsts: dict[str, Case] = {}
    for case in CASES:
        firsts.setdefault(case.target, case)
    start = time.perf_counter()
    rows = run_table(list(firsts.values()) if args.quick else CASES)
    document = {
        "benchmark": "bad_input",
        "cases": len(rows),
        "passed": sum(row["passed"] for row in rows),
        "tracebacks": sum(row["traceback"] for row in rows),
        "wall_time_s": time.perf_counter() - start,
        "rows": rows,
    }
    write_output(args.json, json.dumps(document, indent=1) + "\n")
    if args.markdown is not None:
        write_output(args.markdown, markdown(document))
    for row in rows:
        if not row["passed"]:
            print(f"FAILED {row['target']} {row['input']}: {'; '.join(row['problems'])}")
    print(
        f"{document['passed']}/{document['cases']} cases refused as expected, "
        f"{document['tracebacks']} tracebacks, {document['wall_time_s']:.1f} s; "
        f"report in {args.json}"
    )
    return 0 if document["passed"] == document["cases"] else 1
