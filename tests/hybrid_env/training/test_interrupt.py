"""Interrupting ``scripts.train`` loses nothing; a checkpoint that cannot resume is refused first.

One tiny run (PPO over two gripper options, two ``SubprocVecEnv`` workers) in a session of its
own gets a Ctrl-C as a terminal sends it (SIGINT to the whole process group) after its first
checkpoint; the command it prints resumes it and gets a SIGTERM in turn. Their checkpoints then
serve the refusal cases, run in this process.
"""

import json
import os
import re
import shlex
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hybrid_env.training.checkpoints import check_checkpoint, read_sidecar
from hybrid_env.training.config import load_config
from hybrid_env.training.curves import LearningCurve
from hybrid_env.training.interrupts import StopRequest
from hybrid_env.training.session import check_env
from scripts.train import EXIT_INTERRUPTED, main

ROOT = Path(__file__).resolve().parents[3]
CONFIG = "configs/train/ppo_options.yaml"
EVERY = 8
"""Env steps between checkpoints: the first one tells that training steps are being taken."""
BUDGET = 960
"""Env steps of the run: far more than the test lets it take."""
TINY = (
    "env_kwargs.options=[gripper(open), gripper(close)]",
    "env_kwargs.corrected_options=[]",
    "max_episode_steps=3",
    "hyperparameters.n_steps=24",
    "hyperparameters.batch_size=48",
    "hyperparameters.n_epochs=1",
    "n_envs=2",
    "vec_env=subproc",
    f"budget.timesteps={BUDGET}",
    "budget.wall_clock_s=null",
    "evaluation.every_steps=100000",
    "evaluation.episodes=1",
    "evaluation.n_envs=1",
    f"checkpoint.every_steps={EVERY}",
)
"""``--set`` overrides that make the run cheap: two gripper options, short episodes."""
WAIT_S = 240.0
"""Seconds a run may take to reach a checkpoint or to end (a busy 2-core machine)."""
ORPHAN_S = 10.0
"""Seconds within which every process of a run must be gone once it exited."""


def _arguments(runs: Path) -> list[str]:
    words = ["--config", CONFIG, "--no-progress"]
    for item in (*TINY, f"output={runs}"):
        words += ["--set", item]
    return words


def _session_processes(sid: int) -> list[str]:
    """``pid command`` of every live process of session ``sid`` (orphans keep their session)."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            text = stat.read_text()
        except OSError:
            continue  # gone meanwhile
        fields = text.rpartition(")")[2].split()
        if int(fields[3]) == sid and fields[0] != "Z":
            found.append(f"{stat.parent.name} {text[: text.rfind(')') + 1]}")
    return found


def _no_process_left(sid: int) -> list[str]:
    deadline = time.monotonic() + ORPHAN_S
    while (left := _session_processes(sid)) and time.monotonic() < deadline:
        time.sleep(0.2)
    return left


def _interrupt_after(
    command: list[str], checkpoints: Path, after: int, sig: signal.Signals, group: bool
):
    """Run ``command`` in a session of its own; once it wrote a checkpoint past ``after`` env
    steps, send ``sig`` (to its process group if ``group``, as a terminal's Ctrl-C does).

    Returns:
        (exit status, stdout, stderr, processes of the session left alive).
    """
    process = subprocess.Popen(
        command,
        cwd=ROOT,
        env={**os.environ, "MUJOCO_GL": "egl"},
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        deadline = time.monotonic() + WAIT_S
        while process.poll() is None and time.monotonic() < deadline:
            steps = [int(p.stem.split("_")[1]) for p in checkpoints.glob("step_*.json")]
            if steps and max(steps) > after:
                break
            time.sleep(0.05)
        if process.poll() is not None:
            out, err = process.communicate()
            pytest.fail(f"the run ended ({process.returncode}) before the signal: {out}{err}")
        if group:
            os.killpg(process.pid, sig)
        else:
            process.send_signal(sig)
        out, err = process.communicate(timeout=WAIT_S)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()
    return process.returncode, out, err, _no_process_left(process.pid)


def _stopped_at(out: str, sig: signal.Signals) -> int:
    match = re.search(rf"^stopped by {sig.name} at (\d+) env steps$", out, re.MULTILINE)
    assert match, out
    return int(match.group(1))


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """The interrupted run and its resumption: (runs folder, first run, resumed run), each run
    as (exit status, stdout, stderr, processes left)."""
    runs = tmp_path_factory.mktemp("interrupt") / "runs"
    checkpoints = runs / "ppo_options" / "checkpoints"
    command = [sys.executable, "-m", "scripts.train", *_arguments(runs)]
    first = _interrupt_after(command, checkpoints, 0, signal.SIGINT, group=True)
    resume = re.search(r"^resume with: (.+)$", first[1], re.MULTILINE)
    assert resume, first[1]
    words = shlex.split(resume.group(1))
    assert words[:3] == ["python", "-m", "scripts.train"]
    after = _stopped_at(first[1], signal.SIGINT)
    second = _interrupt_after(
        [sys.executable, *words[1:]], checkpoints, after, signal.SIGTERM, group=False
    )
    return runs, first, second


@pytest.mark.slow
def test_ctrl_c_writes_a_checkpoint_of_the_stopped_step_and_exits_130(runs):
    folder, (status, out, err, left), _ = runs
    assert status == EXIT_INTERRUPTED == 130, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    assert "SIGINT: stopping at the next env step" in err
    assert not left, left
    steps = _stopped_at(out, signal.SIGINT)
    assert EVERY < steps < BUDGET
    checkpoint = folder / "ppo_options" / "checkpoints" / f"step_{steps:09d}.zip"
    assert f"checkpoint: {checkpoint} ({steps} env steps)" in out
    config = load_config(ROOT / CONFIG, {"output": str(folder)})
    stored, state = read_sidecar(checkpoint)
    assert state.num_timesteps == steps and state.sim_seconds > 0.0 and state.wall_seconds > 0.0
    assert check_checkpoint(checkpoint, stored, *check_env(stored)) == state
    assert stored.run_dir == config.run_dir
    assert f"--resume {checkpoint}" in out


@pytest.mark.slow
def test_the_printed_command_resumes_the_run_and_sigterm_stops_it_likewise(runs):
    folder, first, (status, out, err, left) = runs
    assert status == 128 + signal.SIGTERM, err
    assert "Traceback" not in err and "SIGTERM: stopping at the next env step" in err, err
    assert not left, left
    before = _stopped_at(first[1], signal.SIGINT)
    steps = _stopped_at(out, signal.SIGTERM)
    assert before < steps < BUDGET
    run_dir = folder / "ppo_options"
    _, resumed = read_sidecar(run_dir / "checkpoints" / f"step_{steps:09d}.zip")
    _, interrupted = read_sidecar(run_dir / "checkpoints" / f"step_{before:09d}.zip")
    assert resumed.sim_seconds > interrupted.sim_seconds
    assert resumed.wall_seconds > interrupted.wall_seconds
    assert resumed.curve[: len(interrupted.curve)] == interrupted.curve
    assert [point.env_steps for point in LearningCurve.load(run_dir / "curve.json").points] == [0]
    assert len(list((run_dir / "tensorboard").iterdir())) == 1  # the same run goes on


def _tree(folder: Path) -> dict[str, tuple[int, int]]:
    return {
        str(path.relative_to(folder)): (path.stat().st_size, path.stat().st_mtime_ns)
        for path in sorted(folder.rglob("*"))
    }


def _corrupt(zip_path: Path) -> None:
    data = bytearray(zip_path.read_bytes())
    middle = len(data) // 2
    data[middle : middle + 64] = bytes(64)
    zip_path.write_bytes(bytes(data))


def _truncate(zip_path: Path) -> None:
    zip_path.write_bytes(zip_path.read_bytes()[: zip_path.stat().st_size // 2])


def _shift_steps(zip_path: Path) -> None:
    sidecar = zip_path.with_suffix(".json")
    text = sidecar.read_text()
    sidecar.write_text(re.sub(r'"num_timesteps": (\d+)', r'"num_timesteps": 1\1', text))


def _garble_sidecar(zip_path: Path) -> None:
    zip_path.with_suffix(".json").write_text('{"version": 1, "kind": "training_checkpoint", ')


def _other_options(zip_path: Path) -> None:
    sidecar = zip_path.with_suffix(".json")
    data = json.loads(sidecar.read_text())
    data["config"]["env_kwargs"]["options"] = ["gripper(open)"]
    sidecar.write_text(json.dumps(data))


@pytest.mark.slow
@pytest.mark.parametrize(
    ("spoil", "message"),
    [
        (_corrupt, r"corrupt or truncated checkpoint zip \(.+\)$"),
        (_truncate, r"corrupt or truncated checkpoint zip \("),
        (_shift_steps, r"the model is at \d+ env steps, its sidecar .* says 1\d+"),
        (_garble_sidecar, r"step_\d+\.json: cannot read it as JSON"),
        (_other_options, r"step_\d+\.json: its config differs from this one in env_kwargs;"),
    ],
    ids=["corrupt", "truncated", "sidecar-steps", "sidecar-garbage", "sidecar-config"],
)
def test_a_checkpoint_that_cannot_resume_is_refused_before_anything_is_written(
    runs, tmp_path, capsys, spoil, message
):
    source, _, _ = runs
    folder = tmp_path / "runs"
    shutil.copytree(source, folder)
    steps = _stopped_at(runs[1][1], signal.SIGINT)
    checkpoint = folder / "ppo_options" / "checkpoints" / f"step_{steps:09d}.zip"
    spoil(checkpoint)
    before = _tree(folder)
    capsys.readouterr()
    assert main([*_arguments(folder), "--resume", str(checkpoint)]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and err.startswith(f"error: --resume {checkpoint}")
    assert re.search(message, err), err
    assert _tree(folder) == before


def test_resume_latest_without_a_checkpoint_says_so_and_writes_nothing(tmp_path, capsys):
    folder = tmp_path / "runs"
    assert main([*_arguments(folder), "--resume", "latest"]) == 2
    _, err = capsys.readouterr()
    assert err == (
        f"error: --resume latest: {folder / 'ppo_options' / 'checkpoints'} holds no checkpoint "
        "to resume (step_<N>.zip with its .json sidecar); start the run without resuming, or "
        "name a checkpoint .zip\n"
    )
    assert not folder.exists()


def test_a_run_folder_that_cannot_be_created_is_refused(tmp_path, capsys):
    blocker = tmp_path / "runs"
    blocker.write_text("a file where the run folders should go\n")
    assert main([*_arguments(blocker), "--set", "budget.timesteps=2"]) == 2
    _, err = capsys.readouterr()
    assert err.startswith("error: configs/train/ppo_options.yaml: field 'output': ")
    assert f"{blocker} is a file, not a folder" in err and err.count("\n") == 1
    assert blocker.read_text() == "a file where the run folders should go\n"


def test_a_stop_request_records_sigterm_says_so_once_and_restores_the_handler(capfd):
    before = signal.getsignal(signal.SIGTERM)
    with StopRequest() as stop:
        assert not stop.requested
        os.kill(os.getpid(), signal.SIGTERM)
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.01)  # the handlers run between bytecodes
        assert stop.requested and stop.signal == signal.SIGTERM
    assert signal.getsignal(signal.SIGTERM) is before
    assert (
        capfd.readouterr().err == "\nSIGTERM: stopping at the next env step to write a checkpoint\n"
    )
