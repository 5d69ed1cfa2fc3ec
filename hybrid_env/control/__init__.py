"""Torque control of the arm: Cartesian impedance, joint impedance, the stiff PD baseline and
gravity compensation, with target filtering, torque-rate limits, the arm's joint sensors and a loop
that runs a controller at every physics step."""

from hybrid_env.control.errors import (
    ControlError,
    ControllerModelError,
    GainError,
    JointStateError,
    OptionError,
    TargetError,
)
from hybrid_env.control.filters import (
    FilterFactors,
    FirstOrderFilter,
    TorqueLimiter,
    filter_factor,
    slerp_step,
)
from hybrid_env.control.gains import (
    CONTROLLER_DEFAULT_STIFFNESS,
    MAX_ROTATIONAL_STIFFNESS,
    MAX_TRANSLATIONAL_STIFFNESS,
)
from hybrid_env.control.impedance import CartesianImpedanceController
from hybrid_env.control.joint import (
    GravityCompensation,
    JointImpedanceController,
    position_controller,
)
from hybrid_env.control.loop import ArmBinding, ControlLoop, TorqueController
from hybrid_env.control.payload import add_mujoco_payload, with_payload
from hybrid_env.control.sensors import JointSensors, SensedState

__all__ = [
    "CONTROLLER_DEFAULT_STIFFNESS",
    "MAX_ROTATIONAL_STIFFNESS",
    "MAX_TRANSLATIONAL_STIFFNESS",
    "ArmBinding",
    "CartesianImpedanceController",
    "ControlError",
    "ControlLoop",
    "ControllerModelError",
    "FilterFactors",
    "FirstOrderFilter",
    "GainError",
    "GravityCompensation",
    "JointImpedanceController",
    "JointSensors",
    "JointStateError",
    "OptionError",
    "SensedState",
    "TargetError",
    "TorqueController",
    "TorqueLimiter",
    "add_mujoco_payload",
    "filter_factor",
    "position_controller",
    "slerp_step",
    "with_payload",
]
