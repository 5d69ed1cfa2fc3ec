"""The local process pool: values, errors and deaths as outcomes, fresh or reused workers,
workers that ignore stop signals and die with their parent."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import execution_tasks as tasks
import pytest
from execution_tasks import wait_for_pids
from processes import alive, wait_gone

from hybrid_env.execution import (
    ExecutionError,
    Outcome,
    ProcessPoolBackend,
    TaskArgumentError,
    TaskFunctionError,
    TaskResultError,
    WorkerDiedError,
)

ROOT = Path(__file__).resolve().parents[3]


def _drain(pool: ProcessPoolBackend) -> dict[int, Outcome]:
    """Every outcome of ``pool`` by task id, waiting until nothing is queued or running."""
    outcomes: dict[int, Outcome] = {}
    while pool.busy:
        outcomes.update((o.task_id, o) for o in pool.finished(None))
    return outcomes


def test_values_errors_and_deaths_come_back_as_outcomes() -> None:
    with ProcessPoolBackend(2, tasks_per_process=None) as pool:
        ids = [pool.submit(tasks.square, x) for x in range(3)]
        failing = pool.submit(tasks.fail, "simulator exploded")
        dying = pool.submit(tasks.die, 3)
        odd = pool.submit(tasks.unpicklable, None)
        outcomes = _drain(pool)
    assert [outcomes[i].value for i in ids] == [0, 1, 4]
    assert all(outcomes[i].error is None for i in ids)
    error = outcomes[failing].error
    assert isinstance(error, ValueError) and str(error) == "simulator exploded"
    assert "in worker process" in error.__notes__[0] and "tasks.fail" not in str(error)
    assert isinstance(outcomes[dying].error, WorkerDiedError)
    assert "exited with status 3" in str(outcomes[dying].error)
    assert isinstance(outcomes[odd].error, TaskResultError)
    assert outcomes[odd].argument is None and outcomes[dying].argument == 3


def test_each_task_gets_a_fresh_child_process_by_default() -> None:
    with ProcessPoolBackend(2) as pool:
        for _ in range(3):
            pool.submit(tasks.pid_and_parent, None)
        pids = [outcome.value for outcome in _drain(pool).values()]
    assert len({pid for pid, _ in pids}) == 3
    assert {parent for _, parent in pids} == {os.getpid()}
    assert wait_gone([pid for pid, _ in pids]) == []


def test_reused_workers_run_their_initializer_once() -> None:
    with ProcessPoolBackend(
        2, tasks_per_process=None, initializer=tasks.set_counter, initargs=(10,)
    ) as pool:
        for x in range(6):
            pool.submit(tasks.count, x)
        counts = [outcome.value for outcome in _drain(pool).values()]
        workers = pool.pids
    per_worker: dict[int, list[int]] = {}
    for pid, calls in counts:
        per_worker.setdefault(pid, []).append(calls)
    assert set(per_worker) <= set(workers) and len(workers) == 2
    assert sorted(c for calls in per_worker.values() for c in calls[:1]) == [11] * len(per_worker)
    assert sum(len(calls) for calls in per_worker.values()) == 6
    assert wait_gone(workers) == []


def test_cancel_drops_queued_tasks_and_kills_running_ones(tmp_path: Path) -> None:
    with ProcessPoolBackend(1) as pool:
        running = pool.submit(tasks.sleep_then_echo, {"sleep": 60, "value": 1, "pid_dir": tmp_path})
        queued = pool.submit(tasks.square, 2)
        (pid,) = wait_for_pids(tmp_path, 1)
        assert pool.cancel(running=False) == [queued] and pool.busy == 1
        assert pool.cancel(running=True) == [running] and pool.busy == 0
        assert not alive(pid)
        assert pool.finished(0.0) == []


def test_workers_ignore_sigint_and_sigterm(tmp_path: Path) -> None:
    with ProcessPoolBackend(1) as pool:
        pool.submit(tasks.sleep_then_echo, {"sleep": 1.0, "value": "done", "pid_dir": tmp_path})
        (pid,) = wait_for_pids(tmp_path, 1)
        os.kill(pid, signal.SIGINT)
        os.kill(pid, signal.SIGTERM)
        (outcome,) = _drain(pool).values()
    assert outcome.error is None and outcome.value == "done"


def test_workers_die_with_a_parent_killed_by_sigkill(tmp_path: Path) -> None:
    task = {"sleep": 600, "value": 0, "pid_dir": str(tmp_path)}
    code = (
        "import sys, execution_tasks as t\n"
        "from hybrid_env.execution import ProcessPoolBackend\n"
        "pool = ProcessPoolBackend(2)\n"
        "for _ in range(2):\n"
        f"    pool.submit(t.sleep_then_echo, {task!r})\n"
        "while pool.busy:\n"
        "    pool.finished(None)\n"
    )
    environment = os.environ | {"PYTHONPATH": f"{ROOT}{os.pathsep}{ROOT / 'tests'}"}
    parent = subprocess.Popen([sys.executable, "-c", code], cwd=ROOT, env=environment)
    try:
        workers = wait_for_pids(tmp_path, 2)
        parent.kill()
        parent.wait()
        assert wait_gone(workers) == []
    finally:
        parent.kill()


def test_a_pool_refuses_no_workers_unimportable_functions_and_unpicklable_arguments() -> None:
    with pytest.raises(ExecutionError, match="at least one worker"):
        ProcessPoolBackend(0)
    with ProcessPoolBackend(1) as pool:
        with pytest.raises(TaskFunctionError, match="module-level"):
            pool.submit(lambda x: x, 1)
        with pytest.raises(TaskArgumentError, match="cannot be sent to a worker"):
            pool.submit(tasks.square, lambda: None)
        assert pool.busy == 0 and pool.pids == []
