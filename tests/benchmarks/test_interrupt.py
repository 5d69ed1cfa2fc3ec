"""Interrupting ``python -m benchmarks.compare_strategies`` mid-grid loses nothing and leaves
nothing behind: Ctrl-C (SIGINT to the process group) exits 130 with every finished episode
journaled, the partial tables written and no process left; the printed command completes the
grid to the table of an uninterrupted run without re-running a journaled episode. SIGKILL of
the main process leaves no worker alive either."""

from __future__ import annotations

import json
import os
import re
import shlex
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from contextlib import suppress
from pathlib import Path

import pytest
from grid_results import deterministic_cells, deterministic_episodes
from processes import alive, descendants, wait_gone

from benchmarks.compare_strategies.cli import main
from benchmarks.compare_strategies.journal import journal_path

ROOT = Path(__file__).resolve().parents[2]
EPISODES = 3
"""Seeds of the grid: two run at once, the third starts when the first ends."""
ARGV = ["--strategies", "planning_only", "--robots", "iiwa14", "--perceptions", "exact"]
ARGV += ["--conditions", "none", "--episodes", str(EPISODES), "--workers", "2", "--no-progress"]
PATIENCE_S = 600.0
"""The longest a test waits for a state of the run (never reached unless something hangs)."""
SIGINT_BIT = 1 << (signal.SIGINT - 1)
"""SIGINT's bit in the ``SigIgn`` mask of ``/proc/<pid>/status``."""


def _start(output: Path) -> subprocess.Popen[bytes]:
    """The benchmark on the tiny grid, in a session of its own (as a shell's foreground job),
    its stderr in ``<output>.stderr``."""
    command = [sys.executable, "-m", "benchmarks.compare_strategies", "--json", str(output), *ARGV]
    with output.with_suffix(".stderr").open("wb") as stderr:
        return subprocess.Popen(
            command,
            cwd=ROOT,
            stdout=subprocess.DEVNULL,
            stderr=stderr,
            start_new_session=True,
            env=os.environ | {"MUJOCO_GL": "egl"},
        )


def _watch(process: subprocess.Popen[bytes], until: Callable[[], bool], seen: set[int]) -> bool:
    """Wait until ``until()`` or the end of ``process``, adding its descendants to ``seen``;
    returns whether ``until()`` came true."""
    deadline = time.monotonic() + PATIENCE_S
    while time.monotonic() < deadline:
        seen |= descendants(process.pid)
        if until():
            return True
        if process.poll() is not None:
            return False
        time.sleep(0.05)
    raise TimeoutError("the benchmark neither reached the state waited for nor ended")


def _lines(path: Path) -> list[str]:
    return path.read_text().splitlines() if path.exists() else []


def _ignores_sigint(pid: int) -> bool:
    """Whether process ``pid`` ignores SIGINT (a worker past its start-up)."""
    with suppress(FileNotFoundError):
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("SigIgn:"):
                return bool(int(line.split()[1], 16) & SIGINT_BIT)
    return False


@pytest.mark.slow
def test_ctrl_c_keeps_every_finished_episode_and_the_rerun_completes_the_table(
    tmp_path: Path,
) -> None:
    output = tmp_path / "interrupted" / "out.json"
    output.parent.mkdir()
    journal = journal_path(output)
    stderr = output.with_suffix(".stderr")
    seen: set[int] = set()
    process = _start(output)
    assert _watch(process, lambda: len(_lines(journal)) >= 1, seen)
    os.killpg(process.pid, signal.SIGINT)  # Ctrl-C: the whole process group
    # no new episode starts; Ctrl-C again, once told, cancels the running ones at once
    if _watch(process, lambda: "again cancels them now" in stderr.read_text(), seen):
        with suppress(ProcessLookupError):
            os.killpg(process.pid, signal.SIGINT)
    assert process.wait(PATIENCE_S) == 130
    message = stderr.read_text().splitlines()[-1]
    found = re.match(
        r"error: interrupted by SIGINT: (\d+) of 3 episodes journaled in (.+?) \(", message
    )
    assert found, message
    kept = int(found[1])
    assert Path(found[2]) == journal
    lines = _lines(journal)
    assert 1 <= kept < EPISODES and len(lines) == kept
    assert len({json.loads(line)["seed"] for line in lines}) == kept
    partial = json.loads(output.read_text())
    assert (partial["executed"], partial["missing"]) == (kept, EPISODES - kept)
    assert partial["cells"][0]["episodes"] == kept and output.with_suffix(".md").exists()
    assert len(seen) >= 2 and [pid for pid in seen if alive(pid)] == []

    resume = shlex.split(message.split("resume with: ", 1)[1])
    rerun = subprocess.run(
        resume, cwd=ROOT, capture_output=True, env=os.environ | {"MUJOCO_GL": "egl"}
    )
    assert rerun.returncode == 0, rerun.stderr.decode()
    completed = json.loads(output.read_text())
    assert completed["executed"] == EPISODES - kept and completed["missing"] == 0
    assert _lines(journal)[:kept] == lines and len(_lines(journal)) == EPISODES

    reference = main(["--json", str(tmp_path / "uninterrupted" / "out.json"), *ARGV])
    assert reference["executed"] == EPISODES
    assert deterministic_episodes(completed) == deterministic_episodes(reference)
    assert deterministic_cells(completed) == deterministic_cells(reference)


@pytest.mark.slow
def test_sigkill_of_the_main_process_leaves_no_worker_alive(tmp_path: Path) -> None:
    seen: set[int] = set()
    process = _start(tmp_path / "out.json")
    try:
        started = _watch(process, lambda: sum(map(_ignores_sigint, seen)) >= 2, seen)
        assert started, "the benchmark ended before its workers started"
        seen |= descendants(process.pid)
        process.kill()
        process.wait()
        assert wait_gone(seen) == []
    finally:
        process.kill()
