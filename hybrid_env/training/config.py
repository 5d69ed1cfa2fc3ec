"""The YAML config of a training run: its schema and loading.

A config (``configs/train/<name>.yaml``) is validated completely when it is loaded, before any
env is built or any training starts: an unknown field, algorithm, env, env argument,
hyperparameter or policy argument, a budget that is not a positive integer, or a combination
that cannot work (HER without a goal env, SAC on discrete options) raises a
:class:`~hybrid_env.errors.TrainingConfigError` subclass whose message names the file, the
field, the value and what is accepted. Values of env arguments are checked by the env itself,
which :func:`hybrid_env.training.session.train` builds once in the main process before training.

An example (version 1); the fields, their bounds and their defaults are those of
:class:`TrainConfig` and the sections it holds::

    version: 1
    kind: training
    name: ppo_options                    # the run folder: <output>/<name>
    algorithm: ppo                       # ppo | sac
    env: hybrid_env/IiwaBlockAssemblyOptions-v0   # or hybrid_env/IiwaBlockAssembly-v0
    env_kwargs: {parameterised: true}    # constructor arguments of the env
    max_episode_steps: 20                # TimeLimit in env steps (default: the registered one)
    observation_keys: [stage]            # the observation entries the policy sees (default: all)
    n_envs: 2                            # parallel training envs
    vec_env: subproc                     # subproc (one process each) | ray | dummy
    ray_address: 127.0.0.1:6379          # vec_env: ray only (default: RAY_ADDRESS, else local)
    ray_num_cpus: 1                      # vec_env: ray only: CPUs reserved per env actor
    seed: 0                              # model and env seeds (env i: seed + i)
    budget: {timesteps: 6000, wall_clock_s: 1800}
    policy: {net_arch: [64, 64], activation_fn: tanh}
    hyperparameters: {n_steps: 64}       # the algorithm's constructor arguments
    her: {n_sampled_goal: 4, goal_selection_strategy: future}   # sac on the goal env only
    evaluation: {every_steps: 1000, episodes: 10, seed: 10000, n_envs: 2}
    checkpoint: {every_steps: 2000, replay_buffer: false}
    output: runs                         # where run folders go

Env steps count every env's steps: with ``n_envs: 2`` one vectorised step is two env steps.
With ``vec_env: ray`` every env lives in a Ray actor, on any node of the cluster
(:mod:`~hybrid_env.training.ray_vec_env`).
"""

from __future__ import annotations

import copy
import inspect
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import (
    Field,
    PrivateAttr,
    StringConstraints,
    ValidationInfo,
    field_validator,
    model_validator,
    with_config,
)
from typing_extensions import TypedDict

from hybrid_env.errors import (
    BudgetError,
    IncompatibleConfigError,
    TrainingConfigError,
    UnknownAlgorithmError,
    UnknownEnvError,
    UnknownEnvKwargError,
    UnknownHyperparameterError,
)
from hybrid_env.training.activations import ActivationName
from skills.schema import STRICT, Issue, PathText, StrictModel, validate
from skills.schema_types import Accepts

OPTIONS_ENV = "hybrid_env/IiwaBlockAssemblyOptions-v0"
LOW_LEVEL_ENV = "hybrid_env/IiwaBlockAssembly-v0"
GOAL_KEYS: tuple[str, ...] = ("observation", "achieved_goal", "desired_goal")
OBSERVATION_KEYS: dict[str, tuple[str, ...]] = {
    OPTIONS_ENV: (*GOAL_KEYS, "stage"),
    LOW_LEVEL_ENV: GOAL_KEYS,
}
"""The observation entries of each env."""
EnvId = Literal[OPTIONS_ENV, LOW_LEVEL_ENV]
"""The envs a config may train on."""
ObservationKey = Literal[OBSERVATION_KEYS[OPTIONS_ENV]]
"""An observation entry of either env (:data:`OBSERVATION_KEYS` says which env has which)."""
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
ADDRESS_PATTERN = r"^(auto|local|(ray://)?[A-Za-z0-9_.\-]+:[0-9]{1,5})$"
"""The Ray addresses accepted: ``auto`` (the cluster this machine belongs to), ``local`` (a new
local instance), ``HOST:PORT`` (a head node's GCS) or ``ray://HOST:PORT`` (Ray Client)."""
RayAddress = Annotated[
    str,
    StringConstraints(pattern=ADDRESS_PATTERN),
    Accepts("auto, local, HOST:PORT or ray://HOST:PORT"),
]
"""A Ray cluster's address (see :func:`hybrid_env.training.ray_vec_env.connect`)."""


class Budget(StrictModel, frozen=True):
    """How long to train.

    Attributes:
        timesteps: env steps, all training envs together.
        wall_clock_s: stop earlier after this many seconds of wall-clock time (None: no limit).
    """

    timesteps: int = Field(ge=1)
    wall_clock_s: float | None = Field(None, gt=0)


class EvaluationConfig(StrictModel, frozen=True):
    """Periodic evaluation: ``episodes`` deterministic episodes every ``every_steps`` env steps,
    on ``n_envs`` envs seeded ``seed``, ``seed + 1``, ... before every evaluation."""

    every_steps: int = Field(1000, ge=1)
    episodes: int = Field(10, ge=1)
    seed: int = Field(10_000, ge=0)
    n_envs: int = Field(1, ge=1)


class CheckpointConfig(StrictModel, frozen=True):
    """A checkpoint every ``every_steps`` env steps (and at the end); ``replay_buffer`` saves an
    off-policy algorithm's replay buffer too."""

    every_steps: int = Field(5000, ge=1)
    replay_buffer: bool = False


@with_config(STRICT)
class PolicyKwargs(TypedDict, total=False):
    """The policy arguments a config may set, passed on as given (SB3's defaults otherwise):
    ``net_arch`` (hidden layer sizes), ``log_std_init`` (log of the initial action σ),
    ``ortho_init`` (ppo only) and ``activation_fn``."""

    net_arch: list[int] | dict[str, list[int]]
    log_std_init: float
    ortho_init: bool
    activation_fn: ActivationName


class HerSettings(StrictModel, frozen=True):
    """Hindsight experience replay: the arguments of SB3's ``HerReplayBuffer``."""

    n_sampled_goal: int = Field(4, ge=1)
    goal_selection_strategy: Literal["future", "final", "episode"] = "future"


class TrainConfig(StrictModel, frozen=True):
    """A validated training config (see the module documentation).

    Attributes:
        name: the run folder's name.
        algorithm, env: the SB3 algorithm and the env id.
        env_kwargs: the env's constructor arguments.
        max_episode_steps: the TimeLimit in env steps (None: the registered one).
        observation_keys: the observation entries the policy sees (None: all).
        n_envs, vec_env, seed: the parallel training envs, their kind and the first seed.
        ray_address, ray_num_cpus: with ``vec_env: ray``, the cluster (None: ``RAY_ADDRESS``,
            else a local instance) and the CPUs reserved for each env's actor.
        budget, evaluation, checkpoint: see their classes.
        policy, hyperparameters: the policy's and the algorithm's constructor arguments.
        her_settings: hindsight experience replay (None: none); :attr:`her` as a dict.
        output: where run folders go.
    """

    kind: Literal["training"]
    version: Literal[1]
    name: str = Field(min_length=1)
    algorithm: Literal["ppo", "sac"]
    env: EnvId
    env_kwargs: dict[str, Any] = Field(default_factory=dict)
    max_episode_steps: int | None = Field(None, ge=1)
    observation_keys: tuple[ObservationKey, ...] | None = Field(None, min_length=1, strict=False)
    n_envs: int = Field(1, ge=1)
    vec_env: Literal["subproc", "ray", "dummy"] = "subproc"
    ray_address: RayAddress | None = None
    ray_num_cpus: float = Field(1.0, gt=0)
    seed: int = Field(0, ge=0)
    budget: Budget
    policy: PolicyKwargs = Field(default_factory=dict)
    hyperparameters: dict[str, Any] = Field(default_factory=dict)
    her_settings: HerSettings | None = Field(None, alias="her")
    evaluation: EvaluationConfig = EvaluationConfig()
    checkpoint: CheckpointConfig = CheckpointConfig()
    output: PathText = Path("runs")
    _raw: dict[str, Any] = PrivateAttr(default_factory=dict)
    _source: Path | None = PrivateAttr(default=None)

    @property
    def raw(self) -> dict[str, Any]:
        """The config as plain data (after overrides), stored with every checkpoint."""
        return self._raw

    @property
    def source(self) -> Path | None:
        """The file it came from (None when built from a mapping)."""
        return self._source

    @property
    def her(self) -> dict[str, Any] | None:
        """The ``HerReplayBuffer`` arguments, every one given (None: no HER)."""
        return None if self.her_settings is None else self.her_settings.model_dump()

    @property
    def run_dir(self) -> Path:
        """The run folder: ``output / name``."""
        return self.output / self.name

    @property
    def is_goal_env(self) -> bool:
        """Whether the env is goal-conditioned with a vectorised ``compute_reward`` (HER)."""
        return self.env == LOW_LEVEL_ENV

    @model_validator(mode="after")
    def _ray_settings_need_ray(self) -> TrainConfig:
        settings = sorted({"ray_address", "ray_num_cpus"} & self.model_fields_set)
        if settings and self.vec_env != "ray":
            raise IncompatibleConfigError(
                f"has {', '.join(settings)}, a setting of vec_env: ray, "
                f"but vec_env is {self.vec_env}"
            )
        return self

    @field_validator("env_kwargs")
    @classmethod
    def _env_takes_the_arguments(cls, value: dict[str, Any], info: ValidationInfo) -> Any:
        env, algorithm = info.data.get("env"), info.data.get("algorithm")
        if env is None:
            return value
        accepted = env_arguments(env)
        bad = sorted(set(value) - accepted)
        if bad:
            raise UnknownEnvKwargError(
                f"has argument(s) {bad} that {env} does not take; "
                f"accepted: {', '.join(sorted(accepted))}"
            )
        if algorithm == "sac" and env == OPTIONS_ENV and value.get("parameterised") is not True:
            raise IncompatibleConfigError(
                "lacks parameterised: true, and sac needs a continuous action space"
            )
        return value

    @field_validator("observation_keys")
    @classmethod
    def _env_observes_the_keys(cls, value: tuple[str, ...] | None, info: ValidationInfo) -> Any:
        env = info.data.get("env")
        if value is None or env is None:
            return value
        bad = [key for key in value if key not in OBSERVATION_KEYS[env]]
        if bad:
            raise TrainingConfigError(
                f"has {bad}, which {env} does not observe; "
                f"accepted: {', '.join(OBSERVATION_KEYS[env])}"
            )
        return value

    @field_validator("policy")
    @classmethod
    def _ortho_init_for_ppo(cls, value: PolicyKwargs, info: ValidationInfo) -> Any:
        if "ortho_init" in value and info.data.get("algorithm") not in (None, "ppo"):
            raise UnknownHyperparameterError("has ortho_init, which applies to ppo only")
        return value

    @field_validator("hyperparameters")
    @classmethod
    def _algorithm_takes_them(cls, value: dict[str, Any], info: ValidationInfo) -> Any:
        algorithm = info.data.get("algorithm")
        if algorithm is None:
            return value
        allowed = algorithm_arguments(algorithm)
        bad = sorted(set(value) - allowed)
        if bad:
            raise UnknownHyperparameterError(
                f"has {bad}, which {algorithm} does not take here; "
                f"accepted: {', '.join(sorted(allowed))}"
            )
        return value

    @field_validator("her_settings")
    @classmethod
    def _her_fits(cls, value: HerSettings | None, info: ValidationInfo) -> Any:
        if value is None:
            return value
        if info.data.get("algorithm") != "sac":
            raise IncompatibleConfigError("is set, but her needs an off-policy algorithm (sac)")
        if info.data.get("env") != LOW_LEVEL_ENV:
            raise IncompatibleConfigError(
                f"is set, but her needs a goal env with a vectorised compute_reward "
                f"({LOW_LEVEL_ENV})"
            )
        keys = info.data.get("observation_keys")
        if keys is not None and set(keys) != set(GOAL_KEYS):
            raise IncompatibleConfigError(
                f"is set, but her needs observation_keys {list(GOAL_KEYS)}, got {list(keys)}"
            )
        return value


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
        TrainingConfigError: (a subclass) unreadable, or an invalid entry (see the module
            documentation).
    """
    path = Path(path)
    try:
        spec = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as exc:
        raise TrainingConfigError(f"{path}: cannot read the training config ({exc})") from exc
    if isinstance(spec, Mapping):
        spec = merge(spec, overrides or {})
    return parse_config(spec, source=path)


def parse_config(spec: Mapping[str, Any], source: Path | None = None) -> TrainConfig:
    """Validate a config given as plain data (see :func:`load_config`)."""
    config = validate(TrainConfig, spec, source or "<config>", _error_class)
    config._raw = copy.deepcopy(dict(spec))
    config._source = source
    return config


def _error_class(issue: Issue) -> type[TrainingConfigError]:
    """The exception of a schema issue: named after the field where one is precise."""
    field = issue.path.split(".")[0].split("[")[0]
    if field == "policy" and issue.kind == "unknown":
        return UnknownHyperparameterError
    precise = {"algorithm": UnknownAlgorithmError, "env": UnknownEnvError, "budget": BudgetError}
    return precise.get(field, TrainingConfigError)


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
