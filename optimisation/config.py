"""The YAML config of a DMP optimisation run: its schema and loading.

A config (``configs/optimisation/<name>.yaml``) is validated completely when it is loaded, before
anything runs: an unknown or missing field, a value out of range (``σ <= 0``, eliteness ``<= 0``),
a weight of the wrong shape or an unknown updater raise a :class:`~optimisation.errors.ConfigError`
subclass whose message names the file, the field, the value and what is accepted. Relative paths
are relative to the working directory (the repository root for the scripts).

An example (version 1); the fields, their bounds and their defaults are those of
:class:`OptimisationConfig` and the sections it holds::

    version: 1
    kind: optimisation
    robot: iiwa14                      # iiwa14 | iiwa7 (physical mode, synthetic source)
    source:                            # dmp and/or demonstration, or synthetic_grasp alone
      dmp: configs/dmps/iiwa14/grasp.npz             # a stored CartesianDMP (the initial mean)
      demonstration: configs/demonstrations/iiwa14/grasp.npz   # the deviation reference;
                                                     # fitted with n_basis when there is no dmp
      synthetic_grasp: {duration: 1.0, depth: 0.1}   # a min-jerk approach straight down from
                                                     # the TCP of the `grasp` configuration
      n_basis: 15                      # for fitting a demonstration or synthetic_grasp
    dims: [x, y, z, rx, ry, rz]        # searched weight rows
    exploration: {sigma: 1.0, unit: forcing, covariance: isotropic}
    updater:                           # name and that updater's parameters (see UpdaterSettings)
      name: pibb
      eliteness: 10
      covariance: {mode: decay, decay: 0.9, min_sigma: 0.1}   # σ bounds in the exploration unit
    samples_per_update: 10
    updates: 10
    mode: kinematic                    # kinematic | physical
    dt: 0.01                           # rollout / cost sampling step (s)
    seed: 0
    costs:                             # name: weight, or name: {weight: w, <parameters>}
      acceleration: 1.0
      deviation: {weight: 1.0e4, metric: path}
      via_point: {weight: 1.0, point: [x, y, z], time: 0.5}
      failure: 1.0                     # physical mode: weight × (1 - grasp success)
    output: outputs/optimisation/grasp # session folder, plots
    physical: {workers: 2, report_episodes: 20}   # physical mode (see PhysicalConfig)
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import yaml
from pydantic import Field, PrivateAttr, ValidationInfo, field_validator

from optimisation.config_sections import (
    CostsConfig,
    Dimensions,
    Exploration,
    PhysicalConfig,
    Positive,
    SourceConfig,
    UpdaterSettings,
)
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
from skills.schema import Issue, PathText, StrictModel, validate

UPDATERS: dict[str, type] = {"pibb": PIBB, "cem": CEM, "cmaes": CMAES, "power": PoWER, "adam": Adam}
"""Updater names and their classes."""
NON_DIFFERENTIABLE_COSTS = ("joint_limits", "failure")


@dataclass(frozen=True)
class CostConfig:
    """One cost term: its name, weight (>= 0) and parameters."""

    name: str
    weight: float
    parameters: dict[str, Any] = field(default_factory=dict)


class OptimisationConfig(StrictModel, frozen=True):
    """A validated optimisation config (see the module docstring).

    Attributes:
        robot, mode, source, dims, exploration, samples_per_update, updates, dt, seed, output,
        physical: as in the file.
        updater_settings: the file's ``updater`` (:attr:`updater`, :attr:`updater_parameters`).
        cost_terms: the file's ``costs`` (:attr:`costs`: the terms of weight > 0).
    """

    kind: Literal["optimisation"]
    version: Literal[1]
    robot: Literal["iiwa14", "iiwa7"] = "iiwa14"
    mode: Literal["kinematic", "physical"] = "kinematic"
    source: SourceConfig
    dims: Dimensions = DIMENSION_NAMES
    exploration: Exploration
    updater_settings: UpdaterSettings = Field(alias="updater")
    cost_terms: CostsConfig = Field(alias="costs")
    samples_per_update: int = Field(10, ge=1)
    updates: int = Field(10, ge=0)
    dt: Positive = 0.01
    seed: int = Field(0, ge=0)
    output: PathText
    physical: PhysicalConfig = PhysicalConfig()
    _path: Path = PrivateAttr(default=Path())
    _raw: dict[str, Any] = PrivateAttr(default_factory=dict)

    @property
    def path(self) -> Path:
        """The file it came from."""
        return self._path

    @property
    def raw(self) -> dict[str, Any]:
        """The parsed YAML mapping."""
        return self._raw

    @property
    def sigma(self) -> float:
        """The initial σ, in :attr:`sigma_unit`."""
        return self.exploration.sigma

    @property
    def sigma_unit(self) -> str:
        """``"forcing"`` or ``"weight"``."""
        return self.exploration.unit

    @property
    def covariance(self) -> str:
        """``"isotropic"`` or ``"full"``."""
        return self.exploration.covariance

    @property
    def updater(self) -> str:
        """The updater's name."""
        return self.updater_settings["name"]

    @property
    def updater_parameters(self) -> dict[str, Any]:
        """The updater's parameters as given (σ-like ones in the exploration unit)."""
        return {k: v for k, v in self.updater_settings.items() if k != "name"}

    @property
    def costs(self) -> tuple[CostConfig, ...]:
        """The cost terms of weight > 0, in the file's order."""
        terms = [(name, getattr(self.cost_terms, name)) for name in self.cost_terms.order]
        return tuple(
            CostConfig(name, term.weight, term.model_dump(exclude={"weight"}))
            for name, term in terms
            if term.weight > 0.0
        )

    def description(self) -> dict[str, Any]:
        """The config as plain data without ``updates`` and ``output``: what a resumed session
        must share with the one in its folder."""
        return {k: v for k, v in self.raw.items() if k not in ("updates", "output")}

    def make_updater(self, sigma_scale: float = 1.0) -> Updater:
        """The updater, with σ-like parameters converted to weight units by ``sigma_scale``."""
        return make_updater(self.updater, self.updater_parameters, sigma_scale)

    @field_validator("updater_settings")
    @classmethod
    def _updater_fits(cls, value: Mapping[str, Any], info: ValidationInfo) -> Any:
        if value["name"] == "adam" and info.data.get("mode", "kinematic") != "kinematic":
            raise ConfigValueError("names 'adam', which needs gradients (mode 'kinematic' only)")
        try:
            make_updater(value["name"], {k: v for k, v in value.items() if k != "name"})
        except UpdaterError as exc:
            raise ConfigValueError(f"has an invalid hyperparameter: {exc}") from exc
        return value

    @field_validator("cost_terms")
    @classmethod
    def _costs_fit(cls, value: CostsConfig, info: ValidationInfo) -> Any:
        if not value.order:
            raise ConfigFieldError("needs at least one cost term")
        if value.failure is not None and info.data.get("mode") != "physical":
            raise ConfigValueError("has failure, a physical-mode cost (grasp success)")
        updater = info.data.get("updater_settings", {}).get("name")
        for name in NON_DIFFERENTIABLE_COSTS:
            term = getattr(value, name)
            if updater == "adam" and term is not None and term.weight > 0.0:
                raise ConfigValueError(f"has {name}, which the 'adam' updater cannot differentiate")
        if all(getattr(value, name).weight == 0.0 for name in value.order):
            raise ConfigValueError("has no term with a weight > 0")
        return value


def make_updater(name: str, parameters: Mapping[str, Any], sigma_scale: float = 1.0) -> Updater:
    """An updater by name; ``min_sigma``, ``max_sigma`` and Adam's ``learning_rate`` are
    multiplied by ``sigma_scale`` (exploration unit -> weight unit).

    Raises:
        UnknownUpdaterError: an unknown name.
        UpdaterError: an invalid hyperparameter.
    """
    if name not in UPDATERS:
        raise UnknownUpdaterError(f"unknown updater {name!r}; accepted: {', '.join(UPDATERS)}")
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
    updater: Updater = UPDATERS[name](**params)
    return updater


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
    config = validate(OptimisationConfig, data, file, _error_class)
    config._path = file
    assert isinstance(data, Mapping)  # validated
    config._raw = dict(data)
    return config


def _error_class(issue: Issue) -> type[ConfigError]:
    """The exception of a schema issue: by field where one is precise, else by its kind."""
    if issue.path == "updater.name" and issue.kind == "value":
        return UnknownUpdaterError
    if issue.kind == "unknown" and issue.path.startswith("costs.") and issue.path.count(".") == 1:
        return UnknownCostError
    kinds: dict[str, type[ConfigError]] = {
        "unknown": ConfigFieldError,
        "missing": ConfigFieldError,
        "type": ConfigShapeError,
        "value": ConfigValueError,
    }
    return kinds[issue.kind]
