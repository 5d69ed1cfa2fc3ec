"""``RayVecEnv``: SB3's ``SubprocVecEnv`` semantics with envs in Ray actors, on one local Ray
instance of the module (loopback only), and ``vec_env: ray`` in a training run that resumes.

The rollouts run on the low-level env (a step is 50 ms simulated, cheap); a seeded rollout
through auto-resets must equal ``DummyVecEnv``'s to 1e-12. The last test kills an actor.
"""

import os
import shutil
import signal
import socket
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv

from hybrid_env.errors import IncompatibleConfigError, TrainingConfigError
from hybrid_env.training.checkpoints import latest_checkpoint, read_sidecar
from hybrid_env.training.config import load_config
from hybrid_env.training.envs import env_factory
from hybrid_env.training.ray_vec_env import (
    EnvActorDiedError,
    RayConnectionError,
    RayVecEnv,
    connect,
)
from hybrid_env.training.session import train

ray = pytest.importorskip("ray")

CONFIG = Path(__file__).resolve().parents[3] / "configs" / "train" / "sac_her_lowlevel.yaml"
EPISODE = 12
"""Env steps of an episode (TimeLimit): a 50-step rollout auto-resets four times."""
STEPS = 50
"""Vectorised steps of the compared rollouts."""
SEED = 7
"""The first env seed of the compared rollouts."""
TOLERANCE = 1e-12
"""Largest difference allowed between the Ray and the in-process rollout (observation units)."""
N_ENVS = 2


@pytest.fixture(scope="module")
def local_ray():
    """One local Ray instance for the module, on the loopback interface, in a temporary folder
    of its own (so no other Ray instance of this machine is found or disturbed)."""
    from ray._private import ray_constants

    assert not ray_constants.ENABLE_RAY_CLUSTER, "tests/conftest.py keeps Ray on 127.0.0.1"
    folder = tempfile.mkdtemp(prefix="rv")  # short: Ray's socket paths live under it
    ray.init(address="local", num_cpus=4, include_dashboard=False, _temp_dir=folder)
    yield ray.get_runtime_context().gcs_address
    ray.shutdown()
    shutil.rmtree(folder, ignore_errors=True)


@pytest.fixture(scope="module")
def config():
    return load_config(CONFIG, {"max_episode_steps": EPISODE, "vec_env": "ray"})


@pytest.fixture(scope="module")
def envs(local_ray, config):
    """Two envs in Ray actors and the same two in this process."""
    on_ray = RayVecEnv([env_factory(config, SEED + i + 1) for i in range(N_ENVS)])
    in_process = DummyVecEnv([env_factory(config, None) for _ in range(N_ENVS)])
    yield on_ray, in_process
    on_ray.close()
    in_process.close()


def _largest_difference(a, b) -> float:
    if isinstance(a, dict):
        assert a.keys() == b.keys()
        return max(_largest_difference(a[key], b[key]) for key in a)
    return float(np.max(np.abs(np.asarray(a, dtype=float) - np.asarray(b, dtype=float))))


def test_a_seeded_rollout_equals_the_in_process_one_through_auto_resets(envs):
    on_ray, in_process = envs
    for vec in envs:
        vec.seed(SEED)
    worst = _largest_difference(on_ray.reset(), in_process.reset())
    rng = np.random.default_rng(SEED)
    low, high = on_ray.action_space.low, on_ray.action_space.high
    terminals = 0
    for _ in range(STEPS):
        actions = rng.uniform(low, high, size=(N_ENVS, *low.shape)).astype(np.float32)
        obs, rewards, dones, infos = on_ray.step(actions)
        obs_d, rewards_d, dones_d, infos_d = in_process.step(actions)
        worst = max(worst, _largest_difference(obs, obs_d), _largest_difference(rewards, rewards_d))
        assert dones.tolist() == dones_d.tolist()
        for info, info_d in zip(infos, infos_d, strict=True):
            assert info["TimeLimit.truncated"] == info_d["TimeLimit.truncated"]
            assert ("terminal_observation" in info) == ("terminal_observation" in info_d)
            if "terminal_observation" in info:
                terminals += 1
                terminal = info["terminal_observation"]
                worst = max(worst, _largest_difference(terminal, info_d["terminal_observation"]))
                assert on_ray.observation_space.contains(
                    {key: value.astype(np.float32) for key, value in terminal.items()}
                )
    assert terminals == N_ENVS * (STEPS // EPISODE)
    assert worst <= TOLERANCE


def test_seeds_count_once_and_the_env_api_matches(envs):
    on_ray, in_process = envs
    for vec in envs:
        vec.seed(SEED + 10)
    seeded = on_ray.reset()
    assert _largest_difference(seeded, in_process.reset()) <= TOLERANCE
    unseeded = on_ray.reset()  # the seeds were used once: the envs' generators go on
    assert _largest_difference(unseeded, in_process.reset()) <= TOLERANCE
    assert _largest_difference(seeded, unseeded) > 1e-3
    assert all(
        on_ray.observation_space[key].shape == value.shape[1:] for key, value in seeded.items()
    )

    assert on_ray.env_is_wrapped(Monitor) == [True, True]
    assert on_ray.env_is_wrapped(Monitor, indices=[1]) == [True]
    assert on_ray.get_attr("render_mode") == in_process.get_attr("render_mode")
    on_ray.set_attr("marker", 3.5, indices=1)
    assert on_ray.get_attr("marker", indices=[1]) == [3.5]
    assert not on_ray.has_attr("marker")  # env 0 has none
    achieved, desired = seeded["achieved_goal"], seeded["desired_goal"]
    rewards = on_ray.env_method("compute_reward", achieved, desired, {})
    expected = in_process.env_method("compute_reward", achieved, desired, {})
    assert _largest_difference(rewards, expected) <= TOLERANCE
    with pytest.raises(AttributeError, match="no_such_method") as raised:
        on_ray.env_method("no_such_method", indices=[0])
    assert "raised by env 0 of 2" in "\n".join(raised.value.__notes__)


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def test_an_unreachable_or_malformed_address_is_refused_before_training(
    local_ray, tmp_path, monkeypatch
):
    address = f"127.0.0.1:{_free_port()}"
    with pytest.raises(RayConnectionError, match=rf"cannot reach the Ray cluster at {address}: "):
        connect(address)
    monkeypatch.setenv("RAY_ADDRESS", "nowhere")
    with pytest.raises(RayConnectionError, match=r"'nowhere' \(from RAY_ADDRESS\) is malformed"):
        connect(None)
    monkeypatch.delenv("RAY_ADDRESS")
    connect(local_ray)  # the connected cluster's own address: kept
    with pytest.raises(TrainingConfigError, match=r"'ray_address' must be auto, local, HOST:PORT"):
        load_config(CONFIG, {"vec_env": "ray", "ray_address": "nowhere"})
    with pytest.raises(
        IncompatibleConfigError, match="has ray_num_cpus, a setting of vec_env: ray"
    ):
        load_config(CONFIG, {"ray_num_cpus": 2})
    with pytest.raises(
        TrainingConfigError, match="'vec_env' is 'rey'; accepted: subproc, ray, dummy"
    ):
        load_config(CONFIG, {"vec_env": "rey"})
    config = load_config(CONFIG, _tiny(tmp_path, 48, ray_address=address))
    with pytest.raises(RayConnectionError, match=address):
        train(config, progress=False)
    assert not config.run_dir.exists()


def _tiny(output: Path, steps: int, **extra) -> dict:
    """Overrides of the SAC config for a run of ``steps`` env steps on Ray (one training and
    one evaluation env, each an actor; checkpoints and evaluations every 48 steps)."""
    return {
        "max_episode_steps": EPISODE,
        "vec_env": "ray",
        "ray_num_cpus": 0.5,
        "n_envs": 1,
        "hyperparameters": {"buffer_size": 2000, "learning_starts": 24, "batch_size": 16},
        "budget": {"timesteps": steps, "wall_clock_s": None},
        "evaluation": {"every_steps": 48, "episodes": 1, "n_envs": 1},
        "checkpoint": {"every_steps": 48},
        "output": str(output),
        **extra,
    }


@pytest.mark.slow
def test_a_run_on_ray_checkpoints_and_resumes(local_ray, tmp_path):
    first = train(load_config(CONFIG, _tiny(tmp_path, 48)), progress=False)
    assert first.num_timesteps == 48 and first.checkpoint.name == "step_000000048.zip"
    first_seconds = read_sidecar(first.checkpoint)[1].sim_seconds
    config = load_config(CONFIG, _tiny(tmp_path, 96))
    resumed = train(config, resume="latest", progress=False)
    assert resumed.num_timesteps == 96
    assert latest_checkpoint(config.run_dir).name == "step_000000096.zip"
    _, state = read_sidecar(resumed.checkpoint)
    assert state.num_timesteps == 96 and state.sim_seconds == pytest.approx(2 * first_seconds)
    assert [point.env_steps for point in resumed.curve.points] == [0, 48, 96]


def test_a_dead_actor_is_named_and_closing_kills_every_actor(envs):
    on_ray, _ = envs
    on_ray.reset()  # the live env must be steppable: xdist may run this test first in the module
    pid = int(on_ray.places[1].rsplit("pid ", 1)[1])
    os.kill(pid, signal.SIGKILL)
    actions = np.zeros((N_ENVS, *on_ray.action_space.shape), dtype=np.float32)
    with pytest.raises(EnvActorDiedError, match=rf"env 1 of 2 \(node 127.0.0.1, pid {pid}\) died"):
        on_ray.step(actions)
    on_ray.close()
    # ray.kill is asynchronous (it goes through the GCS, a call goes to the actor directly): a
    # call right after close may still be answered, so every actor must be dead within 30 s
    deadline = time.monotonic() + 30.0
    for actor in on_ray.actors:
        with pytest.raises(ray.exceptions.RayActorError):
            while time.monotonic() < deadline:
                ray.get(actor.describe.remote(), timeout=30)
                time.sleep(0.1)
