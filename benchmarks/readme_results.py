"""Write the README's results table from a ``benchmarks.compare_strategies`` JSON output.

The table sits between the markers ``<!-- results:begin -->`` and ``<!-- results:end -->``;
everything between them is replaced (atomically), the rest of the README is left as it is.
One row per strategy × robot × perception: the assembled count with its 95 % Wilson interval for
each goal-offset condition, then the median final position and orientation errors, the largest
peak contact force per category, the safety audit (the largest joint speed ÷ its limit, the
longest stretch of robot–environment force above 150 N, the episodes that broke a limit of those
audited: :func:`hybrid_env.evaluation.limit_violations`) and the setup effort, all over the
row's conditions. Below the table: when
and on which machine the run was made, and the command that regenerates it.

Usage: ``python -m benchmarks.readme_results --json OUT.json [--readme README.md]``
"""

from __future__ import annotations

import json
import math
import re
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from benchmarks.compare_strategies.report import training_text
from hybrid_env.evaluation import episode_key, finite_median, limit_violations
from hybrid_env.scene.contacts import PEAK_FORCE_KEYS
from skills.cli import CommandError, make_parser, run_main
from skills.file_arguments import existing_file, loadable
from skills.fileio import atomic_write_text

BEGIN = "<!-- results:begin -->"
END = "<!-- results:end -->"
CONDITION_TITLES = {
    "none": "no offset",
    "x16": "+16 cm along x",
    "x40": "+40 cm along x",
    "uniform16": "uniform ±16 cm",
    "uniform8": "uniform ±8 cm",
}


class ReadmeError(CommandError):
    """A README without the results markers, or a JSON that is not a strategy comparison."""


def results_table(document: dict[str, Any]) -> str:
    """The Markdown table and its provenance lines for a compare_strategies ``document``."""
    if document.get("benchmark") != "compare_strategies":
        raise ReadmeError("the JSON is not a benchmarks.compare_strategies output")
    conditions = list(document["grid"]["conditions"])
    rows: dict[tuple[str, str, str, str], dict[str, dict[str, Any]]] = {}
    for cell in document["cells"]:
        model = cell.get("robot_model", "ideal")
        key = (cell["strategy"], cell["robot"], model, cell["perception"])
        rows.setdefault(key, {})[cell["condition"]] = cell
    titles = [CONDITION_TITLES.get(name, name) for name in conditions]
    header = ["strategy", "robot", "perception", *titles]
    header += ["position error (mm)", "orientation error (°)"]
    header += ["peak force: environment / block / person / self (N)"]
    header += ["safety: speed ÷ limit, env > 150 N, broken", "setup"]
    lines = ["| " + " | ".join(header) + " |", "|" + " --- |" * len(header)]
    episodes = {episode_key(r): r for r in document["episodes"]}
    for (strategy, robot, model, perception), cells in rows.items():
        counts = []
        for name in conditions:
            c = cells[name]
            low, high = c["success_ci95"]
            counts.append(f"{c['successes']}/{c['episodes']} ({100 * low:.0f}–{100 * high:.0f} %)")
        members = [r for k, r in episodes.items() if k[:4] == (strategy, robot, model, perception)]
        position = finite_median([1000.0 * r["position_error"] for r in members])
        orientation = finite_median([math.degrees(r["orientation_error"]) for r in members])
        forces = " / ".join(
            f"{max(finite):.0f}" if finite else "—"
            for finite in (
                [r[key] for r in members if math.isfinite(r[key])] for key in PEAK_FORCE_KEYS
            )
        )
        setup = next(iter(cells.values()))["setup"]
        effort = (
            f"{len(setup['configurations'])} configurations, "
            f"{setup['demonstration_count']} demonstrations "
            f"({setup['demonstration_duration_s']:.1f} s, "
            f"{setup['demonstration_path_length_m']:.2f} m){training_text(setup)}"
        )
        lines.append(
            "| "
            + " | ".join(
                [
                    strategy,
                    robot if model == "ideal" else f"{robot} ({model})",
                    perception,
                    *counts,
                    f"{position:.2f}",
                    f"{orientation:.2f}",
                    forces,
                    _audit(members),
                    effort,
                ]
            )
            + " |"
        )
    machine = document["machine"]
    seeds = document["grid"]["seeds"]
    lines += [
        "",
        f"Seeds {seeds[0]}–{seeds[-1]} in every cell; errors are medians over the row's "
        f"episodes; run on {machine['platform']} ({machine['cpu_count']} CPUs, "
        f"{machine['workers']} workers, Python {machine['python']}).",
        "Regenerate: `" + " ".join(_relative(document["command"])) + "`, then "
        "`python -m benchmarks.readme_results --json " + _json_argument(document) + "`.",
    ]
    return "\n".join(lines) + "\n"


def _audit(members: Sequence[dict[str, Any]]) -> str:
    """The row's safety audit: the largest joint speed ÷ limit, the longest stretch of
    robot–environment force above 150 N (ms) and the episodes that broke a limit of those
    audited; "—" for a run before the audit."""
    audited = [(r, broken) for r in members if (broken := limit_violations(r)) is not None]
    if not audited:
        return "—"
    speed = max(r["peak_speed_ratio"] for r, _ in audited)
    over = max(1e3 * r["environment_over_limit"] for r, _ in audited)
    broken = sum(bool(b) for _, b in audited)
    return f"{speed:.2f}, {over:.0f} ms, {broken} of {len(audited)}"


def _relative(command: Sequence[str]) -> list[str]:
    """The stored command with the interpreter shown as ``python``."""
    if not command:
        return ["python", "-m", "benchmarks.compare_strategies"]
    return ["python", *command[1:]]


def _json_argument(document: dict[str, Any]) -> str:
    command = list(document["command"])
    if "--json" in command and command.index("--json") + 1 < len(command):
        return command[command.index("--json") + 1]
    return "OUT.json"


def update_readme(readme: Path, table: str) -> None:
    """Replace the text between the results markers of ``readme`` with ``table``."""
    text = readme.read_text(encoding="utf-8")
    pattern = re.compile(re.escape(BEGIN) + r".*?" + re.escape(END), re.DOTALL)
    if not pattern.search(text):
        raise ReadmeError(f"{readme} has no {BEGIN} … {END} block")
    new = pattern.sub(lambda _: f"{BEGIN}\n{table}{END}", text, count=1)
    atomic_write_text(readme, new)


def read_document(path: Path) -> dict[str, Any]:
    """The compare_strategies output in ``path``.

    Raises:
        ReadmeError: the file is not JSON, or not a complete compare_strategies output.
    """
    try:
        document = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ReadmeError(f"{path} is not JSON ({exc})") from exc
    if not isinstance(document, dict):
        raise ReadmeError(f"{path} holds a JSON {type(document).__name__}, not an object")
    try:
        results_table(document)
    except (KeyError, IndexError, TypeError, ValueError) as exc:
        raise ReadmeError(
            f"{path} is not a complete compare_strategies output ({type(exc).__name__}: {exc})"
        ) from exc
    return document


def main(argv: list[str] | None = None) -> None:
    """Parse the command line and update the README."""
    parser = make_parser("benchmarks.readme_results", __doc__)
    parser.add_argument(
        "--json",
        type=loadable(existing_file(".json"), read_document),
        required=True,
        help="a compare_strategies output",
    )
    parser.add_argument(
        "--readme",
        type=existing_file(".md", what="README", writable=True),
        default="README.md",
        help="the README to update",
    )
    args = parser.parse_args(argv)
    update_readme(args.readme, results_table(read_document(args.json)))
    print(f"updated the results table of {args.readme} from {args.json}")


if __name__ == "__main__":
    sys.exit(run_main(main))
