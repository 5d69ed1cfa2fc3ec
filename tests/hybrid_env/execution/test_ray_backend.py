"""The Ray backend on a real two-node Ray cluster on the loopback interface: the pool's protocol
(values, errors and deaths as outcomes, reused workers and their initializer, cancel), the run
loop's stop, a node removed mid-run that loses no task and reports none twice, the same episode
records as the process pool, and a cluster that cannot be reached refused before any work
starts."""

from __future__ import annotations

import os
import re
import signal
import socket
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import execution_tasks as tasks
import pytest
from execution_tasks import wait_for_pids
from grid_results import deterministic_episodes
from processes import wait_gone

from hybrid_env.execution import (
    BackendSpec,
    ClusterUnreachableError,
    Outcome,
    RayBackend,
    StopSignals,
    TaskResultError,
    WorkerDiedError,
    make_backend,
    run_tasks,
)
from hybrid_env.execution.backend import NODE_ID_CHARS
from hybrid_env.execution.ray_cluster import connect
from skills.cli import run_main

cluster_utils = pytest.importorskip("ray.cluster_utils")

LOOPBACK = "127.0.0.1"
"""The only interface these tests use."""
LONG_S = 600.0
"""A sleep (s) no test waits for: a task that sleeps this long must be cancelled."""


@pytest.fixture(scope="module")
def cluster() -> Iterator[Any]:
    """A two-node Ray cluster (one CPU each) bound to the loopback interface (tests/conftest.py
    sets ``RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0`` before ray is imported), this process
    connected to it once for every test's backends."""
    import ray

    with pytest.MonkeyPatch.context() as patch:
        patch.delenv("RAY_ADDRESS", raising=False)
        ray_cluster = cluster_utils.Cluster(initialize_head=True, head_node_args={"num_cpus": 1})
        try:
            ray_cluster.add_node(num_cpus=1)
            ray_cluster.wait_for_nodes()
            assert ray_cluster.address.startswith(f"{LOOPBACK}:")
            assert connect(ray, ray_cluster.address, None)
            yield ray_cluster
        finally:
            ray.shutdown()
            ray_cluster.shutdown()


def _nodes(cluster: Any) -> set[str]:
    """The cluster's nodes as :attr:`Outcome.node` names them."""
    return {f"{LOOPBACK}/{node.node_id[:NODE_ID_CHARS]}" for node in cluster.list_all_nodes()}


def _drain(backend: RayBackend) -> dict[int, Outcome]:
    """Every outcome of ``backend`` by task id, each id once, until nothing is left."""
    outcomes: dict[int, Outcome] = {}
    while backend.busy:
        for outcome in backend.finished(None):
            assert outcome.task_id not in outcomes
            outcomes[outcome.task_id] = outcome
    return outcomes


def _poll(backend: RayBackend, started: Callable[[], bool], timeout: float = 60.0) -> list[Outcome]:
    """Drive ``backend`` (its actors get their tasks as it collects) until ``started()``; the
    outcomes it collected meanwhile."""
    deadline = time.monotonic() + timeout
    outcomes: list[Outcome] = []
    while not started():
        if time.monotonic() > deadline:
            raise TimeoutError(f"no task started as expected in {timeout} s")
        outcomes += backend.finished(0.05)
    return outcomes


def test_values_errors_and_deaths_come_back_as_outcomes(cluster: Any) -> None:
    with RayBackend(2, address=cluster.address, tasks_per_process=None, max_retries=0) as ray:
        ids = [ray.submit(tasks.square, x) for x in range(3)]
        failing = ray.submit(tasks.fail, "simulator exploded")
        dying = ray.submit(tasks.die, 3)
        odd = ray.submit(tasks.unpicklable, None)
        outcomes = _drain(ray)
    assert ids == [0, 1, 2] and [outcomes[i].value for i in ids] == [0, 1, 4]
    error = outcomes[failing].error
    assert isinstance(error, ValueError) and str(error) == "simulator exploded"
    assert "in worker process" in error.__notes__[0]
    assert isinstance(outcomes[dying].error, WorkerDiedError)
    assert re.search(
        r"did not finish on Ray \(tried 1 times\): worker process \d+ exited with status 3 on ",
        str(outcomes[dying].error),
    )
    assert isinstance(outcomes[odd].error, TaskResultError)
    assert outcomes[odd].argument is None and outcomes[dying].argument == 3
    ran = [outcomes[i] for i in (*ids, failing, odd)]
    assert {outcome.node for outcome in ran} <= _nodes(cluster)
    assert all(0.0 <= o.overhead_s <= o.wait_s and 0.0 <= o.run_s < 60.0 for o in ran)


def test_each_task_runs_in_a_fresh_process_forked_from_one_actor_and_close_ends_both(
    cluster: Any,
) -> None:
    with RayBackend(1, address=cluster.address) as ray:
        for _ in range(3):
            ray.submit(tasks.pid_and_parent, None)
        pids, parents = zip(*(outcome.value for outcome in _drain(ray).values()), strict=True)
    assert len(set(pids)) == 3 and len(set(parents)) == 1 and parents[0] not in pids
    assert wait_gone([*pids, parents[0]]) == []


def test_reused_workers_run_their_initializer_once(cluster: Any) -> None:
    with RayBackend(
        1,
        address=cluster.address,
        tasks_per_process=None,
        initializer=tasks.set_counter,
        initargs=(10,),
    ) as ray:
        for x in range(4):
            ray.submit(tasks.count, x)
        counts = [outcome.value for outcome in _drain(ray).values()]
    per_worker: dict[int, list[int]] = {}
    for pid, calls in counts:
        per_worker.setdefault(pid, []).append(calls)
    assert all(calls == list(range(11, 11 + len(calls))) for calls in per_worker.values())
    assert sum(len(calls) for calls in per_worker.values()) == 4


def test_cancel_drops_queued_tasks_and_kills_running_ones(cluster: Any, tmp_path: Path) -> None:
    with RayBackend(1, address=cluster.address) as ray:
        task = {"sleep": LONG_S, "value": 1, "pid_dir": str(tmp_path)}
        running = ray.submit(tasks.sleep_then_echo, task)
        queued = ray.submit(tasks.square, 2)
        assert _poll(ray, lambda: any(tmp_path.glob("*.pid"))) == []
        (pid,) = wait_for_pids(tmp_path, 1)
        assert ray.cancel(running=False) == [queued] and ray.busy == 1
        assert ray.cancel(running=True) == [running] and ray.busy == 0
        assert wait_gone([pid]) == []
        assert ray.finished(0.0) == []


def test_a_stop_signal_drops_the_queued_tasks_and_cancels_the_running_one(
    cluster: Any, tmp_path: Path
) -> None:
    def interrupt_once_started() -> None:
        wait_for_pids(tmp_path, 1)
        os.kill(os.getpid(), signal.SIGINT)

    threading.Thread(target=interrupt_once_started).start()
    work = [{"sleep": LONG_S, "value": "slow", "pid_dir": str(tmp_path)}]
    work.append({"sleep": 0.0, "value": "never"})
    with RayBackend(1, address=cluster.address) as ray, StopSignals() as stop:
        report = run_tasks(ray, tasks.sleep_then_echo, work, print, stop, grace_s=0.1, notify=str)
    assert report.signum == signal.SIGINT and report.finished == 0
    assert report.dropped == [1] and report.cancelled == [0]
    assert wait_gone(wait_for_pids(tmp_path, 1)) == []


def test_a_node_removed_mid_run_loses_no_task_and_reports_none_twice(
    cluster: Any, tmp_path: Path
) -> None:
    extra = cluster.add_node(num_cpus=1)
    cluster.wait_for_nodes()
    work = [{"sleep": 3.0, "value": value, "dir": str(tmp_path)} for value in range(3)]
    with RayBackend(3, address=cluster.address) as ray:
        ids = [ray.submit(tasks.note_ray_node_then_sleep, task) for task in work]
        early = _poll(ray, lambda: any(tmp_path.glob(f"{extra.node_id}.*.node")))
        cluster.remove_node(extra, allow_graceful=False)
        outcomes = {outcome.task_id: outcome for outcome in early} | _drain(ray)
    assert sorted(outcomes) == ids and [outcomes[i].value for i in ids] == [0, 1, 2]
    assert all(outcome.error is None for outcome in outcomes.values())
    assert {outcome.node for outcome in outcomes.values()} <= _nodes(cluster)
    pids = {path.name.split(".")[1] for path in tmp_path.glob("*.node")}
    assert len(pids) == 4  # three tasks in fresh processes, the removed node's one twice


def _closed_port() -> int:
    """A loopback port nothing listens on."""
    with socket.socket() as probe:
        probe.bind((LOOPBACK, 0))
        return probe.getsockname()[1]


def test_an_unreachable_cluster_is_refused_with_its_reason_before_any_work(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    address = f"{LOOPBACK}:{_closed_port()}"
    with pytest.raises(ClusterUnreachableError, match=rf"at {address}: .*Connection refused"):
        make_backend(BackendSpec("ray", address), 1)
    monkeypatch.setenv("RAY_ADDRESS", address)
    with pytest.raises(ClusterUnreachableError, match=rf"at {address}: .*RAY_ADDRESS"):
        RayBackend(1)
    from benchmarks.compare_strategies.cli import main

    output = tmp_path / "out.json"
    argv = ["--json", str(output), "--strategies", "planning_only", "--robots", "iiwa14"]
    argv += ["--perceptions", "exact", "--conditions", "none", "--episodes", "1"]
    assert run_main(main, [*argv, "--backend", "ray", "--no-progress"]) == 2
    message = capsys.readouterr().err
    assert message.startswith(f"error: cannot reach the Ray cluster at {address}")
    assert message.count("\n") == 1 and not output.with_suffix(".episodes.jsonl").exists()
    assert run_main(main, [*argv, "--address", address]) == 2
    assert "--address: needs --backend ray" in capsys.readouterr().err


@pytest.mark.slow
def test_the_records_are_those_of_the_process_pool(cluster: Any, tmp_path: Path) -> None:
    from benchmarks.compare_strategies.grid import run_grid

    grid: dict[str, Any] = {
        "strategies": ("planning_only",),
        "robots": ("iiwa14",),
        "perceptions": ("exact",),
        "conditions": ("none",),
        "seeds": (0, 1),  # one episode per node
        "progress": False,
        "figures": False,
    }
    pool = run_grid(tmp_path / "pool.json", workers=2, **grid)
    ray = run_grid(
        tmp_path / "ray.json", workers=2, backend=BackendSpec("ray", cluster.address), **grid
    )
    assert ray["executed"] == pool["executed"] == 2
    assert ray["backend"] == f"ray at {cluster.address}"
    assert deterministic_episodes(ray) == deterministic_episodes(pool)
    assert {episode["node"] for episode in ray["episodes"]} == _nodes(cluster)
    assert {episode["node"] for episode in pool["episodes"]} == {socket.gethostname()}
    assert ray["scheduling"]["episodes"] == 2 and ray["scheduling"]["overhead_ratio_max"] < 1.0
