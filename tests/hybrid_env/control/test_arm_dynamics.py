"""The compiled rigid-body dynamics (:mod:`hybrid_env.control.arm_dynamics`) against Pinocchio.

Over random states of both robots' models and of a model with a payload at the TCP, the TCP
pose and Jacobian, ``nonLinearEffects``, the gravity torques, the mass matrix, its inverse and
``C(q, q̇)ᵀ q̇`` must match Pinocchio's to 1e-9, relative to the size of the term (or absolute
below 1). The compiled Cartesian controller, which computes these terms in its kernel, must
command the numpy (Pinocchio) controller's torques on the payload model too.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from hybrid_env.control import CartesianImpedanceController, ControllerModelError, with_payload
from hybrid_env.control.arm_dynamics import ArmDynamics, chain_arrays
from hybrid_env.scene import HOME_Q, build_scene

TOLERANCE = 1e-9
"""Relative to the largest entry of the term, or absolute where that is below 1."""
STATES = 60
"""Random states per model."""


def _models() -> dict[str, tuple[pin.Model, int]]:
    models = {}
    for robot in ("iiwa14", "iiwa7"):
        scene = build_scene(robot=robot)
        models[robot] = (scene.robot.model, scene.robot.tcp_frame)
    model, tcp = models["iiwa14"]
    inertia = np.diag([0.01, 0.02, 0.015])
    models["iiwa14-payload"] = (with_payload(model, 2.5, [0.03, -0.02, 0.08], tcp, inertia), tcp)
    return models


MODELS = _models()


def _error(value: np.ndarray, reference: np.ndarray) -> float:
    return float(np.max(np.abs(value - reference)) / max(1.0, np.max(np.abs(reference))))


def _reference(
    model: pin.Model, frame: int, q: np.ndarray, qd: np.ndarray
) -> dict[str, np.ndarray]:
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    placement = data.oMf[frame].copy()
    mass = pin.crba(model, data, q).copy()
    mass = np.triu(mass) + np.triu(mass, 1).T
    coriolis = pin.computeCoriolisMatrix(model, data, q, qd).copy()
    return {
        "position": placement.translation,
        "rotation": placement.rotation,
        "jacobian": pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL_WORLD_ALIGNED),
        "nonlinear": pin.nonLinearEffects(model, data, q, qd).copy(),
        "gravity": pin.computeGeneralizedGravity(model, data, q).copy(),
        "coriolis_t_qd": coriolis.T @ qd,
        "mass": mass,
        "mass_inverse": pin.computeMinverse(model, data, q).copy(),
    }


@pytest.mark.parametrize("name", list(MODELS))
def test_terms_match_pinocchio(name: str) -> None:
    model, frame = MODELS[name]
    dynamics = ArmDynamics(model, frame)
    rng = np.random.default_rng(19)
    worst: dict[str, float] = {}
    for _ in range(STATES):
        q = rng.uniform(model.lowerPositionLimit, model.upperPositionLimit)
        qd = rng.uniform(-3.0, 3.0, model.nv)
        terms = dynamics.terms(q, qd)
        for key, reference in _reference(model, frame, q, qd).items():
            worst[key] = max(worst.get(key, 0.0), _error(getattr(terms, key), reference))
    assert len(worst) == 8
    assert max(worst.values()) < TOLERANCE, worst


def test_mass_inverse_is_the_inverse() -> None:
    model, frame = MODELS["iiwa7"]
    terms = ArmDynamics(model, frame).terms(np.full(model.nv, 0.4), np.zeros(model.nv))
    np.testing.assert_allclose(terms.mass @ terms.mass_inverse, np.eye(model.nv), atol=1e-12)
    np.testing.assert_array_equal(terms.mass, terms.mass.T)
    np.testing.assert_array_equal(terms.mass_inverse, terms.mass_inverse.T)


def test_payload_changes_the_terms() -> None:
    (plain, frame), (loaded, _) = MODELS["iiwa14"], MODELS["iiwa14-payload"]
    q = np.full(plain.nv, 0.3)
    without = ArmDynamics(plain, frame).terms(q, np.zeros(plain.nv))
    with_load = ArmDynamics(loaded, frame).terms(q, np.zeros(plain.nv))
    assert np.max(np.abs(with_load.gravity - without.gravity)) > 1.0


def test_a_frame_on_an_inner_joint_has_zero_outer_columns() -> None:
    model, _ = MODELS["iiwa14"]
    frame = next(i for i, f in enumerate(model.frames) if f.parentJoint == 4)
    q = np.linspace(-1.0, 1.0, model.nv)
    terms = ArmDynamics(model, frame).terms(q, np.zeros(model.nv))
    reference = _reference(model, frame, q, np.zeros(model.nv))
    assert np.all(terms.jacobian[:, 4:] == 0.0)
    assert _error(terms.jacobian, reference["jacobian"]) < TOLERANCE
    assert _error(terms.position, reference["position"]) < TOLERANCE


def test_unsupported_models_are_refused() -> None:
    model, _ = MODELS["iiwa7"]
    with pytest.raises(ControllerModelError, match="frame_id"):
        chain_arrays(model, model.nframes)
    prismatic = pin.Model()
    joint = prismatic.addJoint(0, pin.JointModelPX(), pin.SE3.Identity(), "slide")
    prismatic.appendBodyToJoint(joint, pin.Inertia.Random(), pin.SE3.Identity())
    with pytest.raises(ControllerModelError, match="not a revolute joint"):
        chain_arrays(prismatic, 0)
    free = pin.Model()
    free.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "free")
    with pytest.raises(ControllerModelError, match="one-degree-of-freedom"):
        chain_arrays(free, 0)


@pytest.mark.parametrize(("damping", "projector"), [("inertia", "dynamic"), ("unit", "kinematic")])
def test_compiled_controller_on_a_payload_model_matches_numpy(damping: str, projector: str) -> None:
    model, frame = MODELS["iiwa14-payload"]
    pair = [
        CartesianImpedanceController(
            model, frame, damping=damping, nullspace_projector=projector, implementation=name
        )
        for name in ("numpy", "compiled")
    ]
    rng = np.random.default_rng(7)
    for controller in pair:
        controller.reset(HOME_Q)
        position = controller.current("position") + np.array([0.05, -0.03, 0.02])
        controller.set_reference(position, controller.current("quaternion"))
    for _ in range(60):
        q = HOME_Q + rng.uniform(-0.3, 0.3, model.nv)
        qd = rng.uniform(-1.0, 1.0, model.nv)
        reference, compiled = pair[0].compute(q, qd), pair[1].compute(q, qd)
        gap = np.abs(reference - compiled) / np.maximum(1.0, np.abs(reference))
        assert gap.max() <= TOLERANCE
