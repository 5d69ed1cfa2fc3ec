"""benchmarks.env_throughput's env rows: both controller implementations for every env case,
with the compiled implementation's speed-up derived from the two rows (no timing asserted)."""

from __future__ import annotations

import pytest

from benchmarks.env_throughput import ENV_CASES, env_rates


def test_env_cases_cover_blocks_and_impedance_modes() -> None:
    cases = {(c["n_blocks"], c["impedance_mode"]) for c in ENV_CASES.values()}
    assert cases == {(1, "fixed"), (3, "fixed"), (1, "variable"), (3, "variable")}
    assert next(iter(ENV_CASES.values())) == {"n_blocks": 1, "impedance_mode": "fixed"}


@pytest.mark.parametrize("case", ["1_block_fixed", "3_blocks_variable"])
def test_env_rates_report_both_implementations(case: str) -> None:
    rows = env_rates("iiwa14", 2, 1, ENV_CASES[case])
    assert set(rows) == {"compiled", "numpy", "compiled_over_numpy"}
    for name in ("compiled", "numpy"):
        row = rows[name]
        assert row["control_freq_hz"] == 20.0
        assert row["env_steps_per_second"] > 0.0
        assert row["physics_steps_per_second_in_env"] == pytest.approx(
            50 * row["env_steps_per_second"], rel=1e-12
        )
        assert row["ratio_env_physics_to_raw"] == pytest.approx(
            row["physics_steps_per_second_in_env"] / row["raw_mj_step_per_second_same_states"],
            rel=1e-12,
        )
    derived = rows["compiled_over_numpy"]
    assert derived["env_steps_speedup"] == pytest.approx(
        rows["compiled"]["env_steps_per_second"] / rows["numpy"]["env_steps_per_second"], rel=1e-12
    )
    assert derived["ratio_env_physics_to_raw_numpy"] == rows["numpy"]["ratio_env_physics_to_raw"]


def test_replayed_steps_start_from_each_recorded_state(monkeypatch: pytest.MonkeyPatch) -> None:
    import gymnasium as gym
    import mujoco
    import numpy as np

    import hybrid_env  # noqa: F401  (registers the env ids)
    from benchmarks.env_throughput import REPLAYED_STATE, replayed_step_rate

    env = gym.make("hybrid_env/IiwaBlockAssembly-v0").unwrapped
    env.reset(seed=0)
    size = mujoco.mj_stateSize(env.model, REPLAYED_STATE)
    states = np.empty((3, size))
    for state in states:
        mujoco.mj_getState(env.model, env.data, state, REPLAYED_STATE)
        env.step(np.zeros(env.action_space.shape))
    env.close()
    seen: list[tuple[float, float]] = []
    step = mujoco.mj_step

    def recording_step(model: mujoco.MjModel, data: mujoco.MjData) -> None:
        seen.append((float(data.time), float(data.qpos[0])))
        step(model, data)

    monkeypatch.setattr(mujoco, "mj_step", recording_step)
    assert replayed_step_rate(env.model, states, 4) > 0.0
    assert len(seen) == 12
    restored = mujoco.MjData(env.model)
    for k, state in enumerate(states):
        mujoco.mj_setState(env.model, restored, state, REPLAYED_STATE)
        assert seen[4 * k] == (float(restored.time), float(restored.qpos[0]))
        assert seen[4 * k + 3][0] == pytest.approx(restored.time + 3 * env.model.opt.timestep)
