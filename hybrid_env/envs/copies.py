"""Copies of the low-level env that step exactly as the original: deepcopy, copy and pickle.

A copy is a new env built from the original's constructor arguments (recorded by
:func:`record_arguments`) that then takes the original's state, so that from there it steps as
the original does, to the last bit:

- the simulation: every array of the MuJoCo model (the episode's layout moves the feeder and the
  assembly site in the model, :meth:`hybrid_env.scene.Scene.move_layout`) and the whole
  ``MjData`` (``mj_copyData``: the physics state and every quantity derived from it, the
  solver's warm start, the warnings);
- the numbers of the env's parts (:data:`PARTS`, through :func:`numeric_state`): the
  controller's filtered targets and gains and its torque limiter, the control loop's sensor
  readings and noise, the monitor's flags, the episode's perception errors, the layout, whether
  an episode runs;
- the env's episode state (:data:`EPISODE_STATE`): the reference pose, the current block, the
  last observation, the random generator, the spaces (with their generators), the spec.

Built anew, the copy's parts watch its own data (the monitor's instability check, the
observer). A copy has its own renderer and human-mode window, opened when it first renders.

A copy is refused (:class:`EnvCopyError`) while the control loop runs another controller than
the env's own (a skill switched it, e.g. to gravity compensation for teaching).
"""

from __future__ import annotations

import copy
import functools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, TypeVar

import mujoco
import numpy as np

from hybrid_env.errors import HybridEnvError

PARTS: tuple[str, ...] = (
    "scene",
    "controller",
    "loop",
    "_monitor",
    "_observer",
    "_episode",
    "safety",
)
"""The env's parts whose numbers a copy takes over (:func:`numeric_state`)."""
EPISODE_STATE: tuple[str, ...] = (
    "_ref_pos",
    "_ref_quat",
    "_current",
    "_last_obs",
    "_np_random",
    "_np_random_seed",
    "spec",
    "action_space",
    "observation_space",
)
"""The env's attributes a copy takes over whole (deep copies)."""
PROJECT_PACKAGE = "hybrid_env"
"""The package whose objects :func:`numeric_state` looks into."""

Init = TypeVar("Init", bound=Callable[..., None])


class EnvCopyError(HybridEnvError, TypeError):
    """An env that cannot be copied or pickled faithfully; the message says what to do."""


def record_arguments(init: Init) -> Init:
    """Decorate an env's ``__init__`` to keep (deep copies of) its arguments, from which
    :func:`restore` builds copies."""

    @functools.wraps(init)
    def recording(self: Any, *args: Any, **kwargs: Any) -> None:
        self._arguments = copy.deepcopy((args, kwargs))
        init(self, *args, **kwargs)

    return recording  # type: ignore[return-value]


def _is_number(value: Any) -> bool:
    return value is None or isinstance(value, bool | int | float | str | np.generic)


def _is_part(value: Any) -> bool:
    return type(value).__module__.split(".")[0] == PROJECT_PACKAGE and hasattr(value, "__dict__")


def numeric_state(part: object, seen: set[int] | None = None) -> dict[str, Any]:
    """The numbers of ``part``: its arrays, numbers, flags and strings, those in its dicts, and
    those of the objects of this package that it holds (recursively, each object once).

    Values are references, not copies. Everything else (MuJoCo and Pinocchio models and data,
    settings, callables) is left out: a part built from the same arguments has it already, or
    recomputes it before use.

    Args:
        part: an object of this package (e.g. the env's controller).
        seen: ids of the objects already taken (shared parts are taken once).
    """
    seen = set() if seen is None else seen
    seen.add(id(part))
    state: dict[str, Any] = {}
    for name, value in vars(part).items():
        if _is_number(value) or isinstance(value, np.ndarray):
            state[name] = value
        elif isinstance(value, dict):
            state[name] = {
                key: item
                for key, item in value.items()
                if _is_number(item) or isinstance(item, np.ndarray)
            }
        elif _is_part(value) and id(value) not in seen:
            state[name] = numeric_state(value, seen)
    return state


def _assign(current: Any, value: Any, store: Callable[[Any], None]) -> None:
    """Give ``value`` to a slot now holding ``current``: arrays in place (views into shared
    buffers stay views), anything else through ``store`` where it differs."""
    if isinstance(value, np.ndarray):
        if (
            isinstance(current, np.ndarray)
            and current.shape == value.shape
            and current.dtype == value.dtype
        ):
            np.copyto(current, value)
        else:
            store(value.copy())
    elif not (current is value or (type(current) is type(value) and current == value)):
        store(value)


def load_numeric_state(part: object, state: dict[str, Any]) -> None:
    """Give ``part`` the numbers of :func:`numeric_state` of another part built the same way."""
    for name, value in state.items():
        current = getattr(part, name)
        if isinstance(value, dict) and isinstance(current, dict):
            for key, item in value.items():
                _assign(current.get(key), item, functools.partial(current.__setitem__, key))
        elif isinstance(value, dict):
            load_numeric_state(current, value)
        else:
            _assign(current, value, functools.partial(setattr, part, name))


@dataclass
class EnvSnapshot:
    """What a copy takes over from an env (see the module documentation); references.

    Attributes:
        model: the env's MuJoCo model.
        data: the env's MuJoCo data.
        parts: :func:`numeric_state` of each of :data:`PARTS`.
        episode: the attributes :data:`EPISODE_STATE`.
    """

    model: mujoco.MjModel
    data: mujoco.MjData
    parts: dict[str, dict[str, Any]]
    episode: dict[str, Any]


def snapshot(env: Any) -> EnvSnapshot:
    """What a copy of the low-level ``env`` takes over, now.

    Raises:
        EnvCopyError: the control loop runs another controller than the env's.
    """
    if env.loop.controller is not env.controller:
        raise EnvCopyError(
            f"{type(env).__name__} cannot be copied while its control loop runs another "
            f"controller ({type(env.loop.controller).__name__}); switch back to env.controller "
            "(env.loop.switch(env.controller, env.data)) first"
        )
    seen: set[int] = set()
    parts = {name: numeric_state(getattr(env, name), seen) for name in PARTS}
    episode = {name: getattr(env, name) for name in EPISODE_STATE}
    return EnvSnapshot(env.model, env.data, parts, episode)


def _model_arrays(model: mujoco.MjModel) -> dict[str, np.ndarray]:
    """Every array of ``model`` (views into it) by name."""
    arrays = {}
    for name in dir(model):
        if not name.startswith("_"):
            value = getattr(model, name)
            if isinstance(value, np.ndarray):
                arrays[name] = value
    return arrays


def restore(
    cls: type[Any], arguments: tuple[tuple[Any, ...], dict[str, Any]], state: EnvSnapshot
) -> Any:
    """A new ``cls(*args, **kwargs)`` that takes over ``state`` (see the module documentation).

    Args:
        cls: the env class.
        arguments: the positional and keyword arguments it was built with.
        state: :func:`snapshot` of the env copied.
    """
    args, kwargs = copy.deepcopy(arguments)
    env = cls(*args, **kwargs)
    source = _model_arrays(state.model)
    for name, array in _model_arrays(env.model).items():
        np.copyto(array, source[name])
    mujoco.mj_copyData(env.data, env.model, state.data)
    for name, numbers in state.parts.items():
        load_numeric_state(getattr(env, name), numbers)
    for name, value in state.episode.items():
        setattr(env, name, copy.deepcopy(value))
    return env


class FaithfulCopies:
    """Mixin of the low-level env: ``copy.deepcopy``, ``copy.copy`` and pickle give a new env
    that steps exactly as the original (see the module documentation).

    The env's ``__init__`` must be decorated with :func:`record_arguments`.
    """

    _arguments: tuple[tuple[Any, ...], dict[str, Any]]

    def __deepcopy__(self, memo: dict[int, Any]) -> Any:
        clone = restore(type(self), self._arguments, snapshot(self))
        memo[id(self)] = clone
        return clone

    def __reduce__(self) -> tuple[Any, ...]:
        return restore, (type(self), self._arguments, snapshot(self))
