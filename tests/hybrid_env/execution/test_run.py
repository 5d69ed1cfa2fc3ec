"""The run loop: outcomes handed over as they finish; SIGINT/SIGTERM stop scheduling, let the
running tasks finish within the grace period, or cancel them at its end or at a second signal."""

from __future__ import annotations

import os
import signal
import threading
from pathlib import Path
from typing import Any

import execution_tasks as tasks
import pytest
from execution_tasks import wait_for_pids
from processes import alive

from hybrid_env.execution import (
    Outcome,
    ProcessPoolBackend,
    RunInterruptedError,
    StopSignals,
    interrupted,
    run_tasks,
)
from skills.cli import run_main

LONG_S = 600.0
"""A sleep (s) no test waits for: a task that sleeps this long must be cancelled."""


def _task(sleep: float, value: Any, pid_dir: Path | None = None) -> dict[str, Any]:
    return {"sleep": sleep, "value": value, "pid_dir": pid_dir and str(pid_dir)}


def test_every_outcome_is_handed_over_and_nothing_is_left_running() -> None:
    seen: list[Outcome] = []
    with ProcessPoolBackend(2, tasks_per_process=None) as pool, StopSignals() as stop:
        report = run_tasks(pool, tasks.square, range(5), seen.append, stop)
    assert sorted(outcome.value for outcome in seen) == [0, 1, 4, 9, 16]
    assert (report.submitted, report.finished, report.signum) == (5, 5, None)
    assert report.dropped == report.cancelled == []


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_stop_signal_lets_the_running_tasks_finish_and_starts_no_new_one(signum: int) -> None:
    # one worker runs the quick task; its outcome raises the signal while the other worker
    # runs a 1 s task and the freed one starts the next; the fourth never starts
    seen: list[Any] = []

    def on_outcome(outcome: Outcome) -> None:
        seen.append(outcome.value)
        if len(seen) == 1:
            os.kill(os.getpid(), signum)

    work = [_task(0.0, "quick"), _task(1.0, "a"), _task(1.0, "b"), _task(1.0, "never")]
    with ProcessPoolBackend(2, tasks_per_process=None) as pool, StopSignals() as stop:
        report = run_tasks(pool, tasks.sleep_then_echo, work, on_outcome, stop, grace_s=LONG_S)
    assert seen[0] == "quick" and sorted(seen[1:]) == ["a", "b"]
    assert report.signum == signum and report.dropped == [3] and report.cancelled == []
    assert stop.received == [signum]


def test_a_second_signal_cancels_the_running_tasks(tmp_path: Path) -> None:
    messages: list[str] = []

    def notify(text: str) -> None:  # the first signal's notice: press Ctrl-C again
        messages.append(text)
        if len(messages) == 1:
            os.kill(os.getpid(), signal.SIGINT)

    def on_outcome(outcome: Outcome) -> None:
        wait_for_pids(tmp_path, 2)
        os.kill(os.getpid(), signal.SIGINT)

    work = [_task(0.0, "quick"), _task(LONG_S, "slow", tmp_path), _task(LONG_S, "slow", tmp_path)]
    with ProcessPoolBackend(2) as pool, StopSignals() as stop:
        report = run_tasks(
            pool, tasks.sleep_then_echo, work, on_outcome, stop, grace_s=LONG_S, notify=notify
        )
    assert report.finished == 1 and sorted(report.cancelled) == [1, 2]
    assert "SIGINT again cancels them now" in messages[0] and "cancelling the 2" in messages[1]
    assert not any(alive(pid) for pid in wait_for_pids(tmp_path, 2))


def test_the_running_tasks_are_cancelled_at_the_end_of_the_grace_period(tmp_path: Path) -> None:
    def terminate_once_started() -> None:
        wait_for_pids(tmp_path, 1)
        os.kill(os.getpid(), signal.SIGTERM)

    threading.Thread(target=terminate_once_started).start()
    work = [_task(LONG_S, "slow", tmp_path)]
    with ProcessPoolBackend(1) as pool, StopSignals() as stop:
        report = run_tasks(pool, tasks.sleep_then_echo, work, print, stop, grace_s=0.1, notify=str)
    assert report.signum == signal.SIGTERM and report.cancelled == [0]
    assert not alive(wait_for_pids(tmp_path, 1)[0])


def test_stop_signals_come_back_as_they_were() -> None:
    before = signal.getsignal(signal.SIGINT)
    with StopSignals() as stop:
        assert signal.getsignal(signal.SIGINT) != before
        os.kill(os.getpid(), signal.SIGINT)
    assert signal.getsignal(signal.SIGINT) == before and stop.name == "SIGINT"
    inert: list[StopSignals] = []
    thread = threading.Thread(target=lambda: inert.append(StopSignals().__enter__()))
    thread.start()
    thread.join()
    assert signal.getsignal(signal.SIGINT) == before and inert[0].received == []


def test_an_interrupted_run_exits_with_128_plus_the_signal_and_says_how_to_resume(
    capsys: pytest.CaptureFixture[str],
) -> None:
    for signum, status in ((signal.SIGINT, 130), (signal.SIGTERM, 143)):
        with StopSignals() as stop:
            os.kill(os.getpid(), signum)
        error = interrupted(
            stop, "2 of 3 episodes journaled", ["python", "-m", "x", "--json", "a b"]
        )
        assert isinstance(error, RunInterruptedError) and error.exit_status == status

        def main(argv: list[str] | None, error: RunInterruptedError = error) -> int:
            raise error

        assert run_main(main, []) == status
        message = capsys.readouterr().err
        assert message == (
            f"error: interrupted by {signal.Signals(signum).name}: 2 of 3 episodes journaled; "
            f"resume with: python -m x --json 'a b'\n"
        )
