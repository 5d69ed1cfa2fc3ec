"""The YAML config of a training run: schema and validation.

A config (``configs/train/<name>.yaml``) is validated completely when it is loaded, before any
env is built or any training starts: an unknown field, algorithm, env, env argument,
hyperparameter or policy argument, a budget that is not a positive integer, or a combination
that cannot work (HER without a goal env, SAC on discrete options) raises a
:class:`TrainingConfigError` subclass whose message names the file, the field, the value and
what is accepted. Values of env arguments are checked by the env itself, which
:func:`hybrid_env.training.session.train` builds once in the main process before training.

Schema (version 1; defaults in brackets)::

    version: 1
    kind: training
    name: ppo_options                    # the run folder: <output>/<name>
    algorithm: ppo                       # ppo | sac
    env: hybrid_env/IiwaBlockAssemblyOptions-v0   # or hybrid_env/IiwaBlockAssembly-v0
    env_kwargs: {parameterised: true}    # [{}] constructor arguments of the env
    max_episode_steps: 20                # [the registered limit] TimeLimit in env steps
    observation_keys: [stage]            # [all] the observation entries the policy sees
    n_envs: 2                            # [1] parallel training envs
    vec_env: subproc                     # [subproc] subproc (one process each) | dummy
    seed: 0                              # [0] model and env seeds (env i: seed + i)
    budget:
      timesteps: 6000                    # env steps (all envs together), an integer >= 1
      wall_clock_s: 1800                 # [null] stop earlier after this long (s)
    policy: {net_arch: [64, 64]}         # [{}] net_arch, log_std_init, ortho_init,
                                         # activation_fn (tanh | relu)
    hyperparameters: {n_steps: 64}       # [{}] the algorithm's constructor arguments
    her: {n_sampled_goal: 4, goal_selection_strategy: future}   # [null] sac on a goal env
    evaluation:
      every_steps: 1000                  # [1000] env steps between evaluations
      episodes: 10                       # [10] deterministic episodes per evaluation
      seed: 10000                        # [10000] the evaluation envs' seeds (env i: seed + i)
      n_envs: 2                          # [1] parallel evaluation envs
    checkpoint:
      every_steps: 2000                  # [5000] env steps between checkpoints
      replay_buffer: false               # [false] also save an off-policy replay buffer
    output: runs                         # [runs] where run folders go

Env steps count every env's steps: with ``n_envs: 2`` one vectorised step is two env steps.
"""

from __future__ import annotations

import copy
import inspect
import numbers
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from hybrid_env.errors import HybridEnvError

FILE_KIND = "training"
FILE_VERSION = 1
ALGORITHMS: tuple[str, ...] = ("ppo", "sac")
OPTIONS_ENV = "hybrid_env/IiwaBlockAssemblyOptions-v0"
LOW_LEVEL_ENV = "hybrid_env/IiwaBlockAssembly-v0"
ENVS: tuple[str, ...] = (OPTIONS_ENV, LOW_LEVEL_ENV)
VEC_ENVS: tuple[str, ...] = ("subproc", "dummy")
GOAL_KEYS: tuple[str, ...] = ("observation", "achieved_goal", "desired_goal")
OBSERVATION_KEYS: dict[str, tuple[str, ...]] = {
    OPTIONS_ENV: (*GOAL_KEYS, "stage"),
    LOW_LEVEL_ENV: GOAL_KEYS,
}
"""The observation entries of each env."""
POLICY_KEYS: tuple[str, ...] = ("net_arch", "log_std_init", "ortho_init", "activation_fn")
ACTIVATIONS: tuple[str, ...] = ("tanh", "relu")
HER_KEYS: tuple[str, ...] = ("n_sampled_goal", "goal_selection_strategy")
GOAL_STRATEGIES: tuple[str, ...] = ("future", "final", "episode")
RESERVED_HYPERPARAMETERS: frozenset[str] = frozenset(
    {
        "policy",
        "env",
        "seed",
        "tensorboard_log",
        "policy_kwargs",
        "verbose",
        "device",
        "replay_buffer_class",
        "replay_buffer_kwargs",
        "rollout_buffer_class",
        "rollout_buffer_kwargs",
        "action_noise",
        "_init_setup_model",
    }
)
"""Constructor arguments that the config sets elsewhere or that YAML cannot express."""
TOP_LEVEL: tuple[str, ...] = (
    "version",
    "kind",
    "name",
    "algorithm",
    "env",
    "env_kwargs",
    "max_episode_steps",
    "observation_keys",
    "n_envs",
    "vec_env",
    "seed",
    "budget",
    "policy",
    "hyperparameters",
    "her",
    "evaluation",
    "checkpoint",
    "output",
)


class TrainingConfigError(HybridEnvError, ValueError):
    """An invalid training config; the message names the file, the field and what is accepted."""


class ConfigFieldError(TrainingConfigError):
    """A missing or unknown field, or one of the wrong type."""


class UnknownAlgorithmError(TrainingConfigError):
    """An algorithm name that is not known; the message lists the accepted ones."""


class UnknownEnvError(TrainingConfigError):
    """An env id that is not one of the work cell's envs."""


class UnknownEnvKwargError(TrainingConfigError):
    """An env argument that the env's constructor does not take."""


class UnknownHyperparameterError(TrainingConfigError):
    """A hyperparameter or policy argument that the algorithm does not take."""


class BudgetError(TrainingConfigError):
    """A budget that is not a positive number of env steps or seconds."""


class IncompatibleConfigError(TrainingConfigError):
    """Settings that cannot work together (HER without a goal env, SAC on discrete options)."""


@dataclass(frozen=True)
class Budget:
    """How long to train.

    Attributes:
        timesteps: env steps, all training envs together.
        wall_clock_s: stop earlier after this many seconds of wall-clock time (None: no limit).
    """

    timesteps: int
    wall_clock_s: float | None = None


@dataclass(frozen=True)
class EvaluationConfig:
    """Periodic evaluation: ``episodes`` deterministic episodes every ``every_steps`` env steps,
    on ``n_envs`` envs seeded ``seed``, ``seed + 1``, ... before every evaluation."""

    every_steps: int = 1000
    episodes: int = 10
    seed: int = 10_000
    n_envs: int = 1


@dataclass(frozen=True)
class CheckpointConfig:
    """A checkpoint every ``every_steps`` env steps (and at the end); ``replay_buffer`` saves an
    off-policy algorithm's replay buffer too."""

    every_steps: int = 5000
    replay_buffer: bool = False


@dataclass(frozen=True)
class TrainConfig:
    """A validated training config (see the module documentation).

    Attributes:
        raw: the config as plain data (after overrides), stored with every checkpoint.
        source: the file it came from (None when built from a mapping).
    """

    name: str
    algorithm: str
    env: str
    env_kwargs: dict[str, Any]
    max_episode_steps: int | None
    observation_keys: tuple[str, ...] | None
    n_envs: int
    vec_env: str
    seed: int
    budget: Budget
    policy: dict[str, Any]
    hyperparameters: dict[str, Any]
    her: dict[str, Any] | None
    evaluation: EvaluationConfig
    checkpoint: CheckpointConfig
    output: Path
    raw: dict[str, Any] = field(repr=False)
    source: Path | None = None

    @property
    def run_dir(self) -> Path:
        """The run folder: ``output / name``."""
        return self.output / self.name

    @property
    def is_goal_env(self) -> bool:
        """Whether the env is goal-conditioned with a vectorised ``compute_reward`` (HER)."""
        return self.env == LOW_LEVEL_ENV


def merge(base: Mapping[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` with ``overrides`` merged in, nested mappings key by key (copies)."""
    merged = copy.deepcopy(dict(base))
    for key, value in overrides.items():
        if isinstance(value, Mapping) and isinstance(merged.get(key), Mapping):
            merged[key] = merge(merged[key], value)
        else:
            merged[key] = copy.deepcopy(value)
    return merged


def load_config(
    path: str | os.PathLike[str], overrides: Mapping[str, Any] | None = None
) -> TrainConfig:
    """Read and validate a config file, with ``overrides`` merged in first (see :func:`merge`).

    Raises:
        ConfigFieldError: unreadable, or a wrong kind, version or field.
        TrainingConfigError: any other invalid entry (see the module documentation).
    """
    path = Path(path)
    try:
        spec = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigFieldError(f"{path}: cannot read the training config ({exc})") from exc
    if not isinstance(spec, Mapping):
        raise ConfigFieldError(f"{path}: a training config must be a mapping, got {spec!r}")
    return parse_config(merge(spec, overrides or {}), source=path)


def parse_config(spec: Mapping[str, Any], source: Path | None = None) -> TrainConfig:
    """Validate a config given as plain data (see :func:`load_config`)."""
    where = str(source) if source is not None else "<config>"
    check = _Checker(where)
    unknown = sorted(set(spec) - set(TOP_LEVEL))
    if unknown:
        raise ConfigFieldError(
            f"{where}: unknown field(s) {unknown}; accepted: {', '.join(TOP_LEVEL)}"
        )
    if spec.get("kind") != FILE_KIND:
        raise ConfigFieldError(f"{where}: field 'kind' is {spec.get('kind')!r}, expected training")
    if spec.get("version") != FILE_VERSION:
        raise ConfigFieldError(
            f"{where}: field 'version' is {spec.get('version')!r}, expected {FILE_VERSION}"
        )
    name = check.string(spec, "name")
    algorithm = check.string(spec, "algorithm")
    if algorithm not in ALGORITHMS:
        raise UnknownAlgorithmError(
            f"{where}: field 'algorithm' is {algorithm!r}; accepted: {', '.join(ALGORITHMS)}"
        )
    env = check.string(spec, "env")
    if env not in ENVS:
        raise UnknownEnvError(f"{where}: field 'env' is {env!r}; accepted: {', '.join(ENVS)}")
    env_kwargs = check.mapping(spec, "env_kwargs")
    accepted = env_arguments(env)
    bad = sorted(set(env_kwargs) - accepted)
    if bad:
        raise UnknownEnvKwargError(
            f"{where}: field 'env_kwargs' has argument(s) {bad} that {env} does not take; "
            f"accepted: {', '.join(sorted(accepted))}"
        )
    max_steps = spec.get("max_episode_steps")
    if max_steps is not None:
        max_steps = check.count(spec, "max_episode_steps")
    keys = _observation_keys(spec.get("observation_keys"), env, where)
    budget = _budget(check.mapping(spec, "budget", required=True), where)
    policy = _policy(check.mapping(spec, "policy"), algorithm, where)
    hyperparameters = check.mapping(spec, "hyperparameters")
    allowed = algorithm_arguments(algorithm)
    bad = sorted(set(hyperparameters) - allowed)
    if bad:
        raise UnknownHyperparameterError(
            f"{where}: field 'hyperparameters' has {bad}, which {algorithm} does not take here; "
            f"accepted: {', '.join(sorted(allowed))}"
        )
    her = _her(spec.get("her"), algorithm, env, keys, where)
    if algorithm == "sac" and env == OPTIONS_ENV and env_kwargs.get("parameterised") is not True:
        raise IncompatibleConfigError(
            f"{where}: sac needs a continuous action space; set env_kwargs.parameterised: true"
        )
    vec_env = spec.get("vec_env", "subproc")
    if vec_env not in VEC_ENVS:
        raise ConfigFieldError(
            f"{where}: field 'vec_env' is {vec_env!r}; accepted: {', '.join(VEC_ENVS)}"
        )
    evaluation = check.mapping(spec, "evaluation")
    check.only(evaluation, "evaluation", ("every_steps", "episodes", "seed", "n_envs"))
    checkpoint = check.mapping(spec, "checkpoint")
    check.only(checkpoint, "checkpoint", ("every_steps", "replay_buffer"))
    replay_buffer = checkpoint.get("replay_buffer", False)
    if not isinstance(replay_buffer, bool):
        raise ConfigFieldError(
            f"{where}: field 'checkpoint.replay_buffer' is {replay_buffer!r}, expected a boolean"
        )
    output = spec.get("output", "runs")
    if not isinstance(output, str) or not output:
        raise ConfigFieldError(f"{where}: field 'output' is {output!r}, expected a folder path")
    return TrainConfig(
        name=name,
        algorithm=algorithm,
        env=env,
        env_kwargs=dict(env_kwargs),
        max_episode_steps=max_steps,
        observation_keys=keys,
        n_envs=check.count(spec, "n_envs", default=1),
        vec_env=vec_env,
        seed=check.count(spec, "seed", default=0, minimum=0),
        budget=budget,
        policy=policy,
        hyperparameters=dict(hyperparameters),
        her=her,
        evaluation=EvaluationConfig(
            every_steps=check.count(evaluation, "evaluation.every_steps", default=1000),
            episodes=check.count(evaluation, "evaluation.episodes", default=10),
            seed=check.count(evaluation, "evaluation.seed", default=10_000, minimum=0),
            n_envs=check.count(evaluation, "evaluation.n_envs", default=1),
        ),
        checkpoint=CheckpointConfig(
            every_steps=check.count(checkpoint, "checkpoint.every_steps", default=5000),
            replay_buffer=replay_buffer,
        ),
        output=Path(output),
        raw=copy.deepcopy(dict(spec)),
        source=source,
    )


def env_arguments(env: str) -> frozenset[str]:
    """The constructor arguments of ``env`` (the options env also passes the low-level env's)."""
    from hybrid_env.envs.assembly import IiwaBlockAssemblyEnv
    from hybrid_env.envs.options_env import IiwaBlockAssemblyOptionsEnv

    names = _parameters(IiwaBlockAssemblyEnv)
    if env == OPTIONS_ENV:
        names |= _parameters(IiwaBlockAssemblyOptionsEnv)
    return frozenset(names)


def algorithm_arguments(algorithm: str) -> frozenset[str]:
    """The constructor arguments of ``algorithm`` that a config may set as hyperparameters."""
    return frozenset(_parameters(algorithm_class(algorithm)) - RESERVED_HYPERPARAMETERS)


def algorithm_class(algorithm: str) -> type[Any]:
    """The Stable-Baselines3 class of ``algorithm``."""
    from stable_baselines3 import PPO, SAC

    return {"ppo": PPO, "sac": SAC}[algorithm]


def _parameters(cls: type[Any]) -> set[str]:
    variadic = (inspect.Parameter.VAR_KEYWORD, inspect.Parameter.VAR_POSITIONAL)
    parameters = inspect.signature(cls.__init__).parameters.items()
    return {name for name, p in parameters if name != "self" and p.kind not in variadic}


def _observation_keys(value: Any, env: str, where: str) -> tuple[str, ...] | None:
    if value is None:
        return None
    known = OBSERVATION_KEYS[env]
    if (
        not isinstance(value, list)
        or not value
        or any(not isinstance(key, str) or key not in known for key in value)
    ):
        raise ConfigFieldError(
            f"{where}: field 'observation_keys' is {value!r}, expected a non-empty list of "
            f"{', '.join(known)}"
        )
    return tuple(value)


def _budget(spec: Mapping[str, Any], where: str) -> Budget:
    unknown = sorted(set(spec) - {"timesteps", "wall_clock_s"})
    if unknown:
        raise ConfigFieldError(
            f"{where}: unknown field(s) {unknown} in 'budget'; accepted: timesteps, wall_clock_s"
        )
    steps = spec.get("timesteps")
    if isinstance(steps, bool) or not isinstance(steps, numbers.Integral) or steps < 1:
        raise BudgetError(
            f"{where}: field 'budget.timesteps' must be an integer >= 1 (env steps), got {steps!r}"
        )
    seconds = spec.get("wall_clock_s")
    if seconds is not None and (
        isinstance(seconds, bool) or not isinstance(seconds, numbers.Real) or not seconds > 0
    ):
        raise BudgetError(
            f"{where}: field 'budget.wall_clock_s' must be a number > 0 (s) or null, "
            f"got {seconds!r}"
        )
    return Budget(int(steps), None if seconds is None else float(seconds))


def _policy(spec: Mapping[str, Any], algorithm: str, where: str) -> dict[str, Any]:
    unknown = sorted(set(spec) - set(POLICY_KEYS))
    if unknown:
        raise UnknownHyperparameterError(
            f"{where}: field 'policy' has {unknown}; accepted: {', '.join(POLICY_KEYS)}"
        )
    if "ortho_init" in spec and algorithm != "ppo":
        raise UnknownHyperparameterError(f"{where}: field 'policy.ortho_init' applies to ppo only")
    activation = spec.get("activation_fn", "tanh")
    if activation not in ACTIVATIONS:
        raise ConfigFieldError(
            f"{where}: field 'policy.activation_fn' is {activation!r}; "
            f"accepted: {', '.join(ACTIVATIONS)}"
        )
    return dict(spec)


def _her(
    spec: Any, algorithm: str, env: str, keys: tuple[str, ...] | None, where: str
) -> dict[str, Any] | None:
    if spec is None:
        return None
    if not isinstance(spec, Mapping):
        raise ConfigFieldError(f"{where}: field 'her' is {spec!r}, expected a mapping or null")
    if algorithm != "sac":
        raise IncompatibleConfigError(f"{where}: her needs an off-policy algorithm (sac)")
    if env != LOW_LEVEL_ENV:
        raise IncompatibleConfigError(
            f"{where}: her needs a goal env with a vectorised compute_reward ({LOW_LEVEL_ENV})"
        )
    if keys is not None and set(keys) != set(GOAL_KEYS):
        raise IncompatibleConfigError(
            f"{where}: her needs observation_keys {list(GOAL_KEYS)}, got {list(keys)}"
        )
    unknown = sorted(set(spec) - set(HER_KEYS))
    if unknown:
        raise ConfigFieldError(
            f"{where}: unknown field(s) {unknown} in 'her'; accepted: {', '.join(HER_KEYS)}"
        )
    goals = spec.get("n_sampled_goal", 4)
    if isinstance(goals, bool) or not isinstance(goals, numbers.Integral) or goals < 1:
        raise ConfigFieldError(
            f"{where}: field 'her.n_sampled_goal' must be an integer >= 1, got {goals!r}"
        )
    strategy = spec.get("goal_selection_strategy", "future")
    if strategy not in GOAL_STRATEGIES:
        raise ConfigFieldError(
            f"{where}: field 'her.goal_selection_strategy' is {strategy!r}; "
            f"accepted: {', '.join(GOAL_STRATEGIES)}"
        )
    return {"n_sampled_goal": int(goals), "goal_selection_strategy": strategy}


@dataclass(frozen=True)
class _Checker:
    """Field checks that name the config file in their errors."""

    where: str

    def string(self, spec: Mapping[str, Any], key: str) -> str:
        value = spec.get(key)
        if not isinstance(value, str) or not value:
            raise ConfigFieldError(f"{self.where}: field {key!r} is {value!r}, expected a string")
        return value

    def mapping(
        self, spec: Mapping[str, Any], key: str, required: bool = False
    ) -> Mapping[str, Any]:
        value = spec.get(key)
        if value is None and not required:
            return {}
        if not isinstance(value, Mapping) or any(not isinstance(k, str) for k in value):
            raise ConfigFieldError(f"{self.where}: field {key!r} is {value!r}, expected a mapping")
        return value

    def count(
        self, spec: Mapping[str, Any], key: str, default: int | None = None, minimum: int = 1
    ) -> int:
        value = spec.get(key.rsplit(".", 1)[-1], default)
        if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < minimum:
            raise ConfigFieldError(
                f"{self.where}: field {key!r} must be an integer >= {minimum}, got {value!r}"
            )
        return int(value)

    def only(self, spec: Mapping[str, Any], key: str, accepted: tuple[str, ...]) -> None:
        unknown = sorted(set(spec) - set(accepted))
        if unknown:
            raise ConfigFieldError(
                f"{self.where}: unknown field(s) {unknown} in {key!r}; "
                f"accepted: {', '.join(accepted)}"
            )
