"""Training callbacks: the run clock, evaluation success rate, checkpoints, limits, stopping on
a signal, progress.

They share one :class:`RunClock`, which counts the training envs' simulated seconds and the
run's wall-clock seconds (a resumed run starts from the checkpoint's), so that every evaluation
point and checkpoint carries the same three abscissae: env steps, simulated and wall-clock time.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.vec_env import VecEnv
from tqdm import tqdm

from hybrid_env.errors import HybridEnvError
from hybrid_env.training.checkpoints import RunState
from hybrid_env.training.curves import CurvePoint
from hybrid_env.training.interrupts import StopRequest


@dataclass
class RunClock:
    """Simulated and wall-clock time of a run, and its evaluation points.

    Attributes:
        sim_seconds: simulated time (s) of every training env together.
        wall_offset: wall-clock seconds of the run before this process (a resumed run).
        curve: the evaluation points so far.
    """

    sim_seconds: float = 0.0
    wall_offset: float = 0.0
    curve: list[CurvePoint] = field(default_factory=list)
    _start: float = field(default_factory=time.perf_counter)

    @classmethod
    def resume(cls, state: RunState) -> RunClock:
        """A clock that goes on from ``state``."""
        return cls(state.sim_seconds, state.wall_seconds, list(state.curve))

    @property
    def wall_seconds(self) -> float:
        """Wall-clock time (s) of the run, earlier processes included."""
        return self.wall_offset + time.perf_counter() - self._start

    def state(self, num_timesteps: int) -> RunState:
        """The run state at ``num_timesteps`` env steps."""
        return RunState(num_timesteps, self.sim_seconds, self.wall_seconds, tuple(self.curve))


def _crossed(before: int, now: int, every: int) -> bool:
    """Whether a multiple of ``every`` lies in (before, now]."""
    return now // every > before // every


class ClockCallback(BaseCallback):
    """Adds every training env's ``info["sim_time_s"]`` to the clock and logs it."""

    def __init__(self, clock: RunClock) -> None:
        super().__init__()
        self.clock = clock

    def _on_step(self) -> bool:
        self.clock.sim_seconds += sum(info.get("sim_time_s", 0.0) for info in self.locals["infos"])
        return True

    def _on_rollout_end(self) -> None:
        self.logger.record("time/sim_seconds", self.clock.sim_seconds)
        self.logger.record("time/wall_seconds", self.clock.wall_seconds)


class SuccessEvaluation(BaseCallback):
    """Deterministic evaluation episodes every ``every_steps`` env steps, before training (when
    the run has no point yet) and at its end; reports the success rate (``info["is_success"]``
    of each episode's last step) as ``eval/success_rate``.

    Args:
        env: the evaluation envs, re-seeded with ``seed`` before every evaluation so that every
            evaluation runs the same episodes.
        episodes: episodes per evaluation.
        every_steps: env steps between evaluations.
        seed: the evaluation seed.
        clock: the run clock, whose curve gets the points.
        on_point: called with the curve after every evaluation (e.g. to write it).
        stop: once it is requested, no evaluation starts and a running one is abandoned
            (without a point), so that the run stops at once (None: never).
    """

    def __init__(
        self,
        env: VecEnv,
        episodes: int,
        every_steps: int,
        seed: int,
        clock: RunClock,
        on_point: Callable[[list[CurvePoint]], None],
        stop: StopRequest | None = None,
    ) -> None:
        super().__init__()
        self.env = env
        self.episodes = episodes
        self.every_steps = every_steps
        self.seed = seed
        self.clock = clock
        self.on_point = on_point
        self.stop = stop
        self._last = 0

    def _on_training_start(self) -> None:
        self._last = self.num_timesteps
        if not self.clock.curve:
            self.evaluate()

    def _on_step(self) -> bool:
        if _crossed(self._last, self.num_timesteps, self.every_steps):
            self.evaluate()
        self._last = self.num_timesteps
        return True

    def _on_training_end(self) -> None:
        if not self.clock.curve or self.clock.curve[-1].env_steps != self.num_timesteps:
            self.evaluate()

    def _stopped(self) -> bool:
        return self.stop is not None and self.stop.requested

    def evaluate(self) -> CurvePoint | None:
        """Run one evaluation now and append its point to the curve; None if a stop request
        came before or during it."""
        if self._stopped():
            return None
        sim_seconds, wall_seconds = self.clock.sim_seconds, self.clock.wall_seconds
        successes: list[bool] = []

        def record(local: dict[str, Any], _: dict[str, Any]) -> None:
            if self._stopped():
                raise _EvaluationStopped
            if local["done"]:
                successes.append(bool(local["info"].get("is_success", False)))

        self.env.seed(self.seed)
        try:
            returns, _ = evaluate_policy(
                self.model,
                self.env,
                n_eval_episodes=self.episodes,
                deterministic=True,
                callback=record,
                return_episode_rewards=True,
                warn=False,
            )
        except _EvaluationStopped:
            return None
        point = CurvePoint(
            env_steps=int(self.num_timesteps),
            sim_seconds=sim_seconds,
            wall_seconds=wall_seconds,
            episodes=len(successes),
            successes=int(sum(successes)),
            mean_return=float(np.mean(returns)),
        )
        self.clock.curve.append(point)
        self.logger.record("eval/success_rate", point.success_rate)
        self.logger.record("eval/mean_return", point.mean_return)
        self.logger.dump(self.num_timesteps)
        self.on_point(self.clock.curve)
        return point


class _EvaluationStopped(HybridEnvError):  # noqa: N818 (a control-flow signal, not an error)
    """Raised inside ``evaluate_policy`` to abandon an evaluation on a stop request; caught by
    :meth:`SuccessEvaluation.evaluate`, never seen outside."""


class CheckpointCallback(BaseCallback):
    """Calls ``save(num_timesteps)`` every ``every_steps`` env steps and at the end."""

    def __init__(self, every_steps: int, save: Callable[[int], object]) -> None:
        super().__init__()
        self.every_steps = every_steps
        self.save = save
        self._last = 0
        self._saved = -1

    def _on_training_start(self) -> None:
        self._last = self.num_timesteps

    def _on_step(self) -> bool:
        if _crossed(self._last, self.num_timesteps, self.every_steps):
            self.save(self.num_timesteps)
            self._saved = self.num_timesteps
        self._last = self.num_timesteps
        return True

    def _on_training_end(self) -> None:
        if self._saved != self.num_timesteps:
            self.save(self.num_timesteps)


class WallClockLimit(BaseCallback):
    """Stops training once the run's wall-clock time passes ``seconds``."""

    def __init__(self, clock: RunClock, seconds: float) -> None:
        super().__init__()
        self.clock = clock
        self.seconds = seconds

    def _on_step(self) -> bool:
        return self.clock.wall_seconds < self.seconds


class StopOnRequest(BaseCallback):
    """Stops training at the first env step after ``stop`` was requested (a signal): the run
    then ends as at its budget, with a checkpoint (:class:`CheckpointCallback`)."""

    def __init__(self, stop: StopRequest) -> None:
        super().__init__()
        self.stop = stop

    def _on_step(self) -> bool:
        return not self.stop.requested


class ProgressBar(BaseCallback):
    """A tqdm bar of env steps toward ``total``, with the last evaluation's success rate."""

    def __init__(self, total: int, clock: RunClock) -> None:
        super().__init__()
        self.total = total
        self.clock = clock
        self._bar: tqdm[Any] | None = None

    def _on_training_start(self) -> None:
        self._bar = tqdm(total=self.total, initial=self.num_timesteps, unit="step", smoothing=0.1)

    def _on_step(self) -> bool:
        assert self._bar is not None
        self._bar.update(self.num_timesteps - self._bar.n)
        if self.clock.curve:
            self._bar.set_postfix(success=f"{self.clock.curve[-1].success_rate:.0%}", refresh=False)
        return True

    def _on_training_end(self) -> None:
        if self._bar is not None:
            self._bar.close()
