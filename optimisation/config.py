"""The YAML config of a DMP optimisation run: schema and validation.

A config (``configs/optimisation/<name>.yaml``) is validated completely when it is loaded, before
anything runs: an unknown or missing field, a value out of range (``σ <= 0``, eliteness ``<= 0``),
a weight of the wrong shape or an unknown updater raise a :class:`~optimisation.errors.ConfigError`
subclass whose message names the file, the field, the value and what is accepted. Relative paths
are relative to the working directory (the repository root for the scripts).

Schema (version 1; defaults in brackets)::

    version: 1
    kind: optimisation
    robot: iiwa14                      # [iiwa14] iiwa14 | iiwa7 (physical mode, synthetic source)
    source:                            # dmp and/or demonstration, or synthetic_grasp alone
      dmp: configs/dmps/iiwa14/grasp.npz             # a stored CartesianDMP (the initial mean)
      demonstration: configs/demonstrations/iiwa14/grasp.npz   # the deviation reference;
                                                     # fitted with n_basis when there is no dmp
      synthetic_grasp: {duration: 1.0, depth: 0.1}   # a min-jerk approach straight down from
                                                     # the TCP of the `grasp` configuration
      n_basis: 15                      # [15] for fitting a demonstration or synthetic_grasp
    dims: [x, y, z, rx, ry, rz]        # [all] searched weight rows
    exploration:
      sigma: 1.0                       # initial σ > 0
      unit: forcing                    # [forcing] forcing (published, dmpbbo units) | weight
      covariance: isotropic            # [isotropic] isotropic | full
    updater:
      name: pibb                       # pibb | cem | cmaes | power | adam
      eliteness: 10                    # pibb, power                                     [10]
      elite_fraction: 0.5              # cem                                             [0.5]
      n_best: 10                       # power                                           [10]
      covariance: {mode: decay, decay: 0.9, learning_rate: 1.0, min_sigma: 0.1, max_sigma: 5}
                                       # pibb, cem, power; [fixed]; σ bounds in the exploration unit
      min_sigma: 0.0                   # cmaes step-size bounds, exploration unit
      max_sigma: .inf
      learning_rate: 0.01              # adam (step in the exploration unit), beta1, beta2, epsilon
    samples_per_update: 10             # [10]
    updates: 10                        # [10]
    mode: kinematic                    # [kinematic] kinematic | physical
    dt: 0.01                           # [0.01] rollout / cost sampling step (s)
    seed: 0                            # [0]
    costs:                             # name: weight, or name: {weight: w, <parameters>}
      acceleration: 1.0
      deviation: {weight: 1.0e4, metric: path}       # path | time
      goal: 0.0
      jerk: 0.0
      via_point: {weight: 1.0, point: [x, y, z], time: 0.5, radius: 0.0}
      workspace: {weight: 1.0, low: [x, y, z], high: [x, y, z]}
      joint_limits: {weight: 1.0, margin: 0.1, points: 10}
      failure: 1.0                     # physical mode: weight × (1 - grasp success)
    output: outputs/optimisation/grasp # session folder, plots
    physical:                          # physical mode
      workers: 2                       # [2] simulator processes
      block_seed: 0                    # [0]
      pick_offset: 0.0                 # [0.0] ± m of the feeder position while learning
      report_episodes: 20              # [20] seeded episodes of the before/after report
      report_pick_offset: 0.02         # [0.02] ± m of the feeder position in the report
      configuration: grasp             # [grasp] the stored start configuration
      close_time: 0.6                  # [0.6] s with the gripper closing
      lift: 0.1                        # [0.1] m
      lift_time: 1.0                   # [1.0] s
"""

from __future__ import annotations

import math
import numbers
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from optimisation.errors import (
    ConfigError,
    ConfigFieldError,
    ConfigShapeError,
    ConfigValueError,
    UnknownCostError,
    UnknownUpdaterError,
    UpdaterError,
)
from optimisation.evaluation import DIMENSION_NAMES
from optimisation.gradient import Adam
from optimisation.updaters import CEM, CMAES, PIBB, CovarianceRule, PoWER, Updater

FILE_KIND = "optimisation"
FILE_VERSION = 1
ROBOTS = ("iiwa14", "iiwa7")
MODES = ("kinematic", "physical")
SIGMA_UNITS = ("forcing", "weight")
COVARIANCE_TYPES = ("isotropic", "full")
UPDATER_PARAMETERS: dict[str, tuple[str, ...]] = {
    "pibb": ("eliteness", "covariance"),
    "cem": ("elite_fraction", "covariance"),
    "cmaes": ("min_sigma", "max_sigma"),
    "power": ("n_best", "eliteness", "covariance"),
    "adam": ("learning_rate", "beta1", "beta2", "epsilon"),
}
"""Updater names and the parameters each accepts."""

COST_PARAMETERS: dict[str, dict[str, bool]] = {
    "acceleration": {},
    "jerk": {},
    "deviation": {"metric": False},
    "goal": {},
    "via_point": {"point": True, "time": True, "radius": False},
    "workspace": {"low": True, "high": True},
    "joint_limits": {"margin": False, "points": False},
    "failure": {},
}
"""Cost names and their parameters (True: required)."""

NON_DIFFERENTIABLE_COSTS = ("joint_limits", "failure")


@dataclass(frozen=True)
class SourceConfig:
    """Where the initial DMP and the demonstration come from.

    Attributes:
        dmp: a stored :class:`skills.dmp.CartesianDMP` (the initial mean).
        demonstration: a stored :class:`skills.demonstrations.Demonstration`: the deviation
            reference, and fitted when there is no ``dmp``.
        synthetic_grasp: ``{"duration": s, "depth": m}`` of a synthetic approach.
        n_basis: basis functions of a fit.
    """

    dmp: Path | None = None
    demonstration: Path | None = None
    synthetic_grasp: dict[str, float] | None = None
    n_basis: int = 15


@dataclass(frozen=True)
class CostConfig:
    """One cost term: its name, weight (>= 0) and parameters."""

    name: str
    weight: float
    parameters: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class PhysicalConfig:
    """Settings of the physical mode (see the module docstring)."""

    workers: int = 2
    block_seed: int = 0
    pick_offset: float = 0.0
    report_episodes: int = 20
    report_pick_offset: float = 0.02
    configuration: str = "grasp"
    close_time: float = 0.6
    lift: float = 0.1
    lift_time: float = 1.0


@dataclass(frozen=True)
class OptimisationConfig:
    """A validated optimisation config.

    Attributes:
        path: the file it came from.
        raw: the parsed YAML mapping.
        robot, source, dims, sigma, sigma_unit, covariance, updater, updater_parameters,
        samples_per_update, updates, mode, dt, seed, costs, output, physical: see the module
            docstring.
    """

    path: Path
    raw: dict[str, Any]
    robot: str
    source: SourceConfig
    dims: tuple[str, ...]
    sigma: float
    sigma_unit: str
    covariance: str
    updater: str
    updater_parameters: dict[str, Any]
    samples_per_update: int
    updates: int
    mode: str
    dt: float
    seed: int
    costs: tuple[CostConfig, ...]
    output: Path
    physical: PhysicalConfig

    def description(self) -> dict[str, Any]:
        """The config as plain data without ``updates`` and ``output``: what a resumed session
        must share with the one in its folder."""
        return {k: v for k, v in self.raw.items() if k not in ("updates", "output")}

    def make_updater(self, sigma_scale: float = 1.0) -> Updater:
        """The updater, with σ-like parameters converted to weight units by ``sigma_scale``."""
        return make_updater(self.updater, self.updater_parameters, sigma_scale)


def make_updater(name: str, parameters: Mapping[str, Any], sigma_scale: float = 1.0) -> Updater:
    """An updater by name; ``min_sigma``, ``max_sigma`` and Adam's ``learning_rate`` are
    multiplied by ``sigma_scale`` (exploration unit -> weight unit).

    Raises:
        UnknownUpdaterError: an unknown name.
        UpdaterError: an invalid hyperparameter.
    """
    if name not in UPDATER_PARAMETERS:
        raise UnknownUpdaterError(
            f"unknown updater {name!r}; accepted: {', '.join(UPDATER_PARAMETERS)}"
        )
    params = dict(parameters)
    for key in ("min_sigma", "max_sigma"):
        if key in params:
            params[key] = params[key] * sigma_scale
    if "covariance" in params:
        rule = dict(params["covariance"])
        for key in ("min_sigma", "max_sigma"):
            if key in rule:
                rule[key] = rule[key] * sigma_scale
        params["covariance"] = CovarianceRule(**rule)
    if name == "adam" and "learning_rate" in params:
        params["learning_rate"] = params["learning_rate"] * sigma_scale
    classes: dict[str, type] = {"pibb": PIBB, "cem": CEM, "cmaes": CMAES, "power": PoWER}
    if name == "adam":
        return Adam(**params)
    updater: Updater = classes[name](**params)
    return updater


class _Reader:
    """Typed access to a mapping of a config file, with messages naming file and field."""

    def __init__(self, path: Path, data: object, prefix: str = "") -> None:
        self.path = path
        self.prefix = prefix
        if not isinstance(data, Mapping):
            where = f"field {prefix[:-1]!r}" if prefix else "the file"
            raise ConfigFieldError(f"{path}: {where} must be a mapping, got {type(data).__name__}")
        self.data = dict(data)

    def field_name(self, name: str) -> str:
        return f"{self.prefix}{name}"

    def fail(self, error: type[ConfigError], name: str, message: str) -> ConfigError:
        return error(f"{self.path}: field {self.field_name(name)!r} {message}")

    def allow(self, names: tuple[str, ...] | list[str]) -> None:
        unknown = sorted(set(self.data) - set(names))
        if unknown:
            raise ConfigFieldError(
                f"{self.path}: unknown field(s) {', '.join(self.prefix + u for u in unknown)}; "
                f"accepted here: {', '.join(names)}"
            )

    def require(self, name: str) -> Any:
        if name not in self.data:
            raise self.fail(ConfigFieldError, name, "is missing")
        return self.data[name]

    def number(
        self,
        name: str,
        default: float | None = None,
        *,
        low: float = -math.inf,
        strict: bool = False,
    ) -> float:
        value = self.require(name) if default is None else self.data.get(name, default)
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            kind = f"a list of {len(value)}" if isinstance(value, list) else repr(value)
            raise self.fail(ConfigShapeError, name, f"must be a number, got {kind}")
        number = float(value)
        if math.isnan(number) or number < low or (strict and number == low):
            relation = ">" if strict else ">="
            raise self.fail(ConfigValueError, name, f"must be {relation} {low:g}, got {value!r}")
        return number

    def finite(self, name: str, default: float | None = None, **kwargs: Any) -> float:
        number = self.number(name, default, **kwargs)
        if not math.isfinite(number):
            raise self.fail(ConfigValueError, name, f"must be finite, got {number}")
        return number

    def integer(self, name: str, default: int | None = None, *, low: int = 0) -> int:
        value = self.require(name) if default is None else self.data.get(name, default)
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise self.fail(ConfigValueError, name, f"must be an integer >= {low}, got {value!r}")
        return value

    def choice(self, name: str, choices: tuple[str, ...], default: str | None = None) -> str:
        value = self.require(name) if default is None else self.data.get(name, default)
        if value not in choices:
            raise self.fail(ConfigValueError, name, f"is {value!r}; accepted: {', '.join(choices)}")
        return str(value)

    def vector(self, name: str, size: int) -> list[float]:
        value = self.require(name)
        if (
            not isinstance(value, list)
            or len(value) != size
            or not all(isinstance(v, numbers.Real) and not isinstance(v, bool) for v in value)
        ):
            raise self.fail(
                ConfigShapeError, name, f"must be a list of {size} numbers, got {value!r}"
            )
        if not all(math.isfinite(float(v)) for v in value):
            raise self.fail(ConfigValueError, name, f"must be finite, got {value!r}")
        return [float(v) for v in value]

    def section(self, name: str) -> _Reader:
        return _Reader(self.path, self.data.get(name, {}), f"{self.prefix}{name}.")


def load_config(path: str | os.PathLike[str]) -> OptimisationConfig:
    """Read and validate a config file.

    Raises:
        ConfigError: (a subclass) naming the file, the field and what is accepted.
    """
    file = Path(path)
    try:
        data = yaml.safe_load(file.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ConfigFieldError(f"{file}: cannot be read ({exc})") from exc
    except yaml.YAMLError as exc:
        raise ConfigFieldError(f"{file}: not valid YAML ({exc})") from exc
    return parse_config(data, file)


def parse_config(data: object, path: str | os.PathLike[str]) -> OptimisationConfig:
    """Validate a parsed config mapping (see the module docstring).

    Raises:
        ConfigError: (a subclass) naming the file, the field and what is accepted.
    """
    file = Path(path)
    top = _Reader(file, data)
    top.allow(
        [
            "version",
            "kind",
            "robot",
            "source",
            "dims",
            "exploration",
            "updater",
            "samples_per_update",
            "updates",
            "mode",
            "dt",
            "seed",
            "costs",
            "output",
            "physical",
        ]
    )
    if top.require("kind") != FILE_KIND:
        raise top.fail(ConfigValueError, "kind", f"is {top.data['kind']!r}, expected {FILE_KIND!r}")
    if top.require("version") != FILE_VERSION:
        raise top.fail(
            ConfigValueError, "version", f"is {top.data['version']!r}, expected {FILE_VERSION}"
        )
    mode = top.choice("mode", MODES, "kinematic")
    exploration = top.section("exploration")
    exploration.allow(["sigma", "unit", "covariance"])
    sigma = exploration.finite("sigma", low=0.0, strict=True)
    name, parameters = _updater(top.section("updater"), mode)
    costs = _costs(top.section("costs"), mode, name)
    dims = top.data.get("dims", list(DIMENSION_NAMES))
    if (
        not isinstance(dims, list)
        or not dims
        or len(set(dims)) != len(dims)
        or any(d not in DIMENSION_NAMES for d in dims)
    ):
        raise top.fail(
            ConfigValueError,
            "dims",
            f"must list distinct names among {', '.join(DIMENSION_NAMES)}, got {dims!r}",
        )
    output = top.require("output")
    if not isinstance(output, str) or not output:
        raise top.fail(ConfigFieldError, "output", f"must be a folder path, got {output!r}")
    return OptimisationConfig(
        path=file,
        raw=dict(top.data),
        robot=top.choice("robot", ROBOTS, "iiwa14"),
        source=_source(top.section("source")),
        dims=tuple(dims),
        sigma=sigma,
        sigma_unit=exploration.choice("unit", SIGMA_UNITS, "forcing"),
        covariance=exploration.choice("covariance", COVARIANCE_TYPES, "isotropic"),
        updater=name,
        updater_parameters=parameters,
        samples_per_update=top.integer("samples_per_update", 10, low=1),
        updates=top.integer("updates", 10, low=0),
        mode=mode,
        dt=top.finite("dt", 0.01, low=0.0, strict=True),
        seed=top.integer("seed", 0, low=0),
        costs=costs,
        output=Path(output),
        physical=_physical(top.section("physical")),
    )


def _source(reader: _Reader) -> SourceConfig:
    reader.allow(["dmp", "demonstration", "synthetic_grasp", "n_basis"])
    given = [k for k in ("dmp", "demonstration", "synthetic_grasp") if k in reader.data]
    if not given or ("synthetic_grasp" in given and len(given) > 1):
        raise ConfigFieldError(
            f"{reader.path}: field 'source' needs dmp, demonstration (or both), or "
            f"synthetic_grasp alone; got {given or 'none'}"
        )
    n_basis = reader.integer("n_basis", 15, low=1)
    if given == ["synthetic_grasp"]:
        synthetic = reader.section("synthetic_grasp")
        synthetic.allow(["duration", "depth"])
        values = {
            "duration": synthetic.finite("duration", 1.0, low=0.0, strict=True),
            "depth": synthetic.finite("depth", 0.1, low=0.0, strict=True),
        }
        return SourceConfig(synthetic_grasp=values, n_basis=n_basis)
    paths: dict[str, Path] = {}
    for key in given:
        value = reader.data[key]
        if not isinstance(value, str) or not value:
            raise reader.fail(ConfigFieldError, key, f"must be a file path, got {value!r}")
        paths[key] = Path(value)
    return SourceConfig(**paths, n_basis=n_basis)


def _updater(reader: _Reader, mode: str) -> tuple[str, dict[str, Any]]:
    name = reader.require("name")
    if name not in UPDATER_PARAMETERS:
        raise UnknownUpdaterError(
            f"{reader.path}: field 'updater.name' is {name!r}; accepted: "
            f"{', '.join(UPDATER_PARAMETERS)}"
        )
    reader.allow(["name", *UPDATER_PARAMETERS[name]])
    parameters: dict[str, Any] = {}
    for key in UPDATER_PARAMETERS[name]:
        if key not in reader.data:
            continue
        if key == "covariance":
            rule = reader.section("covariance")
            rule.allow(["mode", "decay", "learning_rate", "min_sigma", "max_sigma"])
            parameters[key] = {
                k: (rule.choice(k, ("fixed", "decay", "adapt")) if k == "mode" else rule.number(k))
                for k in rule.data
            }
        elif key == "n_best":
            parameters[key] = reader.integer(key, low=1)
        else:
            parameters[key] = reader.number(key)
    if name == "adam" and mode != "kinematic":
        raise reader.fail(
            ConfigValueError, "name", "'adam' needs gradients, available in mode 'kinematic' only"
        )
    try:
        make_updater(name, parameters)
    except UpdaterError as exc:
        raise ConfigValueError(f"{reader.path}: field 'updater': {exc}") from exc
    return name, parameters


def _costs(reader: _Reader, mode: str, updater: str) -> tuple[CostConfig, ...]:
    if not reader.data:
        raise ConfigFieldError(f"{reader.path}: field 'costs' needs at least one cost term")
    costs = []
    for name, spec in reader.data.items():
        if name not in COST_PARAMETERS:
            raise UnknownCostError(
                f"{reader.path}: field 'costs.{name}' is not a cost; accepted: "
                f"{', '.join(COST_PARAMETERS)}"
            )
        if isinstance(spec, Mapping):
            entry = reader.section(name)
            entry.allow(["weight", *COST_PARAMETERS[name]])
            weight = entry.finite("weight", low=0.0)
            parameters = _cost_parameters(entry, name)
        else:
            weight = reader.finite(name, low=0.0)
            parameters = _cost_parameters(_Reader(reader.path, {}, f"costs.{name}."), name)
        if name == "failure" and mode != "physical":
            raise reader.fail(ConfigValueError, name, "is a physical-mode cost (grasp success)")
        if updater == "adam" and name in NON_DIFFERENTIABLE_COSTS and weight > 0.0:
            raise reader.fail(
                ConfigValueError, name, "is not differentiable; the 'adam' updater cannot use it"
            )
        if weight > 0.0:
            costs.append(CostConfig(name, weight, parameters))
    if not costs:
        raise ConfigValueError(f"{reader.path}: field 'costs' has no term with a weight > 0")
    return tuple(costs)


def _cost_parameters(entry: _Reader, name: str) -> dict[str, Any]:
    for key, required in COST_PARAMETERS[name].items():
        if required:
            entry.require(key)
    parameters: dict[str, Any] = {}
    if name == "deviation":
        parameters["metric"] = entry.choice("metric", ("path", "time"), "path")
    elif name == "via_point":
        point = entry.require("point")
        size = len(point) if isinstance(point, list) else 0
        if not 1 <= size <= 3:
            raise entry.fail(ConfigShapeError, "point", f"must list 1 to 3 numbers, got {point!r}")
        parameters["point"] = entry.vector("point", size)
        parameters["time"] = entry.finite("time", low=0.0)
        parameters["radius"] = entry.finite("radius", 0.0, low=0.0)
    elif name == "workspace":
        parameters["low"] = entry.vector("low", 3)
        parameters["high"] = entry.vector("high", 3)
        if any(lo > hi for lo, hi in zip(parameters["low"], parameters["high"], strict=True)):
            raise entry.fail(ConfigValueError, "low", "exceeds 'high' in some coordinate")
    elif name == "joint_limits":
        margin = entry.finite("margin", 0.1, low=0.0, strict=True)
        if margin > 0.5:
            raise entry.fail(ConfigValueError, "margin", f"must lie in (0, 0.5], got {margin}")
        parameters["margin"] = margin
        parameters["points"] = entry.integer("points", 10, low=2)
    return parameters


def _physical(reader: _Reader) -> PhysicalConfig:
    reader.allow(list(PhysicalConfig.__dataclass_fields__))
    configuration = reader.data.get("configuration", "grasp")
    if not isinstance(configuration, str) or not configuration.isidentifier():
        raise reader.fail(
            ConfigValueError,
            "configuration",
            f"must be a configuration name, got {configuration!r}",
        )
    return PhysicalConfig(
        workers=reader.integer("workers", 2, low=0),
        block_seed=reader.integer("block_seed", 0, low=0),
        pick_offset=reader.finite("pick_offset", 0.0, low=0.0),
        report_episodes=reader.integer("report_episodes", 20, low=1),
        report_pick_offset=reader.finite("report_pick_offset", 0.02, low=0.0),
        configuration=configuration,
        close_time=reader.finite("close_time", 0.6, low=0.0, strict=True),
        lift=reader.finite("lift", 0.1, low=0.0, strict=True),
        lift_time=reader.finite("lift_time", 1.0, low=0.0, strict=True),
    )
