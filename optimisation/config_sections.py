"""The sections of an optimisation config file (:mod:`optimisation.config`): the value types,
the source, the exploration, the updater settings, the cost terms and the physical mode."""

from __future__ import annotations

import argparse
import math
from collections.abc import Mapping
from typing import Annotated, Any, Literal, Required

from pydantic import (
    AfterValidator,
    Discriminator,
    Field,
    PrivateAttr,
    Tag,
    model_validator,
    with_config,
)
from typing_extensions import TypedDict

from optimisation.errors import ConfigFieldError, ConfigValueError
from optimisation.evaluation import DIMENSION_NAMES
from optimisation.updaters import COVARIANCE_MODES
from skills.arguments import host_port
from skills.schema import STRICT, PathText, StrictModel
from skills.schema_types import Accepts


def _not_nan(value: float) -> float:
    if math.isnan(value):
        raise ValueError("NaN")
    return value


def _host_port(address: str) -> str:
    """``HOST:PORT`` (see :func:`skills.arguments.host_port`), else ``ValueError``."""
    try:
        host, port = host_port()(address)
    except argparse.ArgumentTypeError as exc:
        raise ValueError(str(exc)) from exc
    return f"{host}:{port}"


def _distinct(names: tuple[str, ...]) -> tuple[str, ...]:
    if len(set(names)) != len(names):
        raise ValueError("repeated names")
    return names


def _identifier(name: str) -> str:
    if not name.isidentifier():
        raise ValueError("not an identifier")
    return name


Number = Annotated[float, AfterValidator(_not_nan), Accepts("a number (not NaN)")]
"""Any number but NaN (infinities allowed: ``max_sigma: .inf``); an updater checks its range."""
Finite = Annotated[float, Field(allow_inf_nan=False)]
"""A finite number."""
NonNegative = Annotated[float, Field(ge=0.0, allow_inf_nan=False)]
"""A finite number >= 0."""
Positive = Annotated[float, Field(gt=0.0, allow_inf_nan=False)]
"""A finite number > 0."""
Vector3 = Annotated[list[Finite], Field(min_length=3, max_length=3)]
"""Three finite numbers (x, y, z)."""
Dimensions = Annotated[
    tuple[Literal[DIMENSION_NAMES], ...],
    Field(min_length=1, strict=False),
    AfterValidator(_distinct),
    Accepts(f"a non-empty list of distinct names among {', '.join(DIMENSION_NAMES)}"),
]
"""Weight rows of a Cartesian DMP, each named once."""
ConfigurationName = Annotated[
    str, AfterValidator(_identifier), Accepts("a configuration name (an identifier)")
]
"""The name of a stored joint configuration."""


@with_config(STRICT)
class CovarianceSettings(TypedDict, total=False):
    """A :class:`~optimisation.updaters.CovarianceRule`'s arguments, passed on as given; σ bounds
    in the exploration unit."""

    mode: Literal[COVARIANCE_MODES]
    decay: Number
    learning_rate: Number
    min_sigma: Number
    max_sigma: Number


@with_config(STRICT)
class PibbSettings(TypedDict, total=False):
    """PI-BB (:class:`~optimisation.updaters.PIBB`) and its arguments."""

    name: Required[Literal["pibb"]]
    eliteness: Number
    covariance: CovarianceSettings


@with_config(STRICT)
class CemSettings(TypedDict, total=False):
    """CEM (:class:`~optimisation.updaters.CEM`) and its arguments."""

    name: Required[Literal["cem"]]
    elite_fraction: Number
    covariance: CovarianceSettings


@with_config(STRICT)
class CmaesSettings(TypedDict, total=False):
    """CMA-ES (:class:`~optimisation.updaters.CMAES`): step-size bounds, exploration unit."""

    name: Required[Literal["cmaes"]]
    min_sigma: Number
    max_sigma: Number


@with_config(STRICT)
class PowerSettings(TypedDict, total=False):
    """PoWER (:class:`~optimisation.updaters.PoWER`) and its arguments."""

    name: Required[Literal["power"]]
    n_best: Annotated[int, Field(ge=1)]
    eliteness: Number
    covariance: CovarianceSettings


@with_config(STRICT)
class AdamSettings(TypedDict, total=False):
    """Adam (:class:`~optimisation.gradient.Adam`): a step in the exploration unit."""

    name: Required[Literal["adam"]]
    learning_rate: Number
    beta1: Number
    beta2: Number
    epsilon: Number


UpdaterSettings = Annotated[
    PibbSettings | CemSettings | CmaesSettings | PowerSettings | AdamSettings,
    Field(discriminator="name"),
]
"""The ``updater`` section: a name and that updater's arguments (only those given)."""


class SyntheticGrasp(StrictModel, frozen=True):
    """A minimum-jerk approach straight down from the TCP of the start configuration.

    Attributes:
        duration: s.
        depth: m.
    """

    duration: Positive = 1.0
    depth: Positive = 0.1


class SourceConfig(StrictModel, frozen=True):
    """Where the initial DMP and the demonstration come from.

    Attributes:
        dmp: a stored :class:`skills.dmp.CartesianDMP` (the initial mean).
        demonstration: a stored :class:`skills.demonstrations.Demonstration`: the deviation
            reference, and fitted when there is no ``dmp``.
        grasp: a synthetic approach instead (:attr:`synthetic_grasp` as a dict).
        n_basis: basis functions of a fit.
    """

    dmp: PathText | None = None
    demonstration: PathText | None = None
    grasp: SyntheticGrasp | None = Field(None, alias="synthetic_grasp")
    n_basis: int = Field(15, ge=1)

    @property
    def synthetic_grasp(self) -> dict[str, float] | None:
        """``{"duration": s, "depth": m}`` of a synthetic approach (None: a stored source)."""
        return None if self.grasp is None else self.grasp.model_dump()

    @model_validator(mode="after")
    def _one_kind_of_source(self) -> SourceConfig:
        kinds = {
            "dmp": self.dmp,
            "demonstration": self.demonstration,
            "synthetic_grasp": self.grasp,
        }
        given = [name for name, value in kinds.items() if value is not None]
        if not given or ("synthetic_grasp" in given and len(given) > 1):
            raise ConfigFieldError(
                f"needs dmp, demonstration (or both), or synthetic_grasp alone; "
                f"got {given or 'none'}"
            )
        return self


class Exploration(StrictModel, frozen=True):
    """The initial search distribution: σ in ``unit``, isotropic or full covariance."""

    sigma: Positive
    unit: Literal["forcing", "weight"] = "forcing"
    covariance: Literal["isotropic", "full"] = "isotropic"


class Weighted(StrictModel, frozen=True):
    """A cost term with a weight only (acceleration, jerk, goal, failure)."""

    weight: NonNegative


class DeviationCost(Weighted, frozen=True):
    """Deviation from the demonstration, along the ``path`` or in ``time``."""

    metric: Literal["path", "time"] = "path"


class ViaPointCost(Weighted, frozen=True):
    """Passing ``point`` (1 to 3 coordinates, m) at ``time`` (s), within ``radius`` (m)."""

    point: Annotated[list[Finite], Field(min_length=1, max_length=3)]
    time: NonNegative
    radius: NonNegative = 0.0


class WorkspaceCost(Weighted, frozen=True):
    """Staying inside the box ``low``–``high`` (m, world)."""

    low: Vector3
    high: Vector3

    @model_validator(mode="after")
    def _low_below_high(self) -> WorkspaceCost:
        if any(lo > hi for lo, hi in zip(self.low, self.high, strict=True)):
            raise ConfigValueError("has low above high in some coordinate")
        return self


class JointLimitsCost(Weighted, frozen=True):
    """Keeping ``margin`` (fraction of each range) from the joint limits at ``points`` points."""

    margin: float = Field(0.1, gt=0.0, le=0.5, allow_inf_nan=False)
    points: int = Field(10, ge=2)


def _weight_or_mapping(value: object) -> str:
    return "mapping" if isinstance(value, Mapping) else "weight"


def _weight_or(model: type[Weighted]) -> Any:
    """A cost entry given as its weight alone or as a mapping; validated to ``model``."""
    return Annotated[
        Annotated[NonNegative, Tag("weight")] | Annotated[model, Tag("mapping")],
        Discriminator(_weight_or_mapping),
        AfterValidator(lambda v: v if isinstance(v, model) else model(weight=v)),
    ]


WeightEntry = _weight_or(Weighted)
DeviationEntry = _weight_or(DeviationCost)
JointLimitsEntry = _weight_or(JointLimitsCost)


class CostsConfig(StrictModel, frozen=True):
    """The cost terms of the config, each optional; :attr:`order` keeps the file's order."""

    acceleration: WeightEntry | None = None
    jerk: WeightEntry | None = None
    deviation: DeviationEntry | None = None
    goal: WeightEntry | None = None
    via_point: ViaPointCost | None = None
    workspace: WorkspaceCost | None = None
    joint_limits: JointLimitsEntry | None = None
    failure: WeightEntry | None = None
    _order: tuple[str, ...] = PrivateAttr(default=())

    @property
    def order(self) -> tuple[str, ...]:
        """The names of the terms given, in the file's order."""
        return self._order

    @model_validator(mode="wrap")
    @classmethod
    def _keep_order(cls, data: Any, handler: Any) -> CostsConfig:
        costs = handler(data)
        costs._order = tuple(data)
        return costs


class PhysicalConfig(StrictModel, frozen=True):
    """Settings of the physical mode.

    Attributes:
        workers: simulator processes (tasks at a time on Ray).
        backend: where the episodes run: ``pool`` (this machine) or ``ray``.
        address: the Ray cluster's ``HOST:PORT`` (``ray`` only; None: ``RAY_ADDRESS``, else a
            local Ray instance).
        block_seed: the blocks' seed.
        pick_offset: ± m of the feeder position while learning.
        report_episodes: seeded episodes of the before/after report.
        report_pick_offset: ± m of the feeder position in the report.
        configuration: the stored start configuration.
        close_time: s with the gripper closing.
        lift: m.
        lift_time: s.
    """

    workers: int = Field(2, ge=0)
    backend: Literal["pool", "ray"] = "pool"
    address: Annotated[str, AfterValidator(_host_port)] | None = None
    block_seed: int = Field(0, ge=0)
    pick_offset: NonNegative = 0.0
    report_episodes: int = Field(20, ge=1)
    report_pick_offset: NonNegative = 0.02
    configuration: ConfigurationName = "grasp"
    close_time: Positive = 0.6
    lift: Positive = 0.1
    lift_time: Positive = 1.0

    @model_validator(mode="after")
    def _address_with_ray(self) -> PhysicalConfig:
        if self.address is not None and self.backend != "ray":
            raise ConfigFieldError(f"address {self.address} needs backend: ray")
        if self.backend == "ray" and self.workers == 0:
            raise ConfigValueError("backend ray needs workers >= 1 (0 runs in this process)")
        return self
