"""The simulation monitor's per-physics-step work as two small compiled (numba) kernels.

:func:`substep_facts` runs after every ``mj_step``: it reads MuJoCo's bad-qacc/qpos/qvel
warning counters, folds the normal force of every robot contact into the peak forces per
contact category (:mod:`hybrid_env.scene.contacts`), and audits the step against the safety
limits of issue 16: the largest |q̇| / speed limit per arm joint and the longest stretch of
robot–environment force above a limit, all in place. :func:`torque_reached` tells
whether a commanded torque reached its limit. They compute what
:meth:`hybrid_env.scene.contacts.ContactCategories.peak_forces` and numpy's comparisons compute
(maxima and comparisons only, so the results are exact; a NaN force propagates as in
``numpy.maximum``), without numpy's per-call overhead.

Units: N (forces), N·m (torques), rad/s (joint speeds), s (stretches).
"""

from __future__ import annotations

import functools

import numba
import numpy as np

from hybrid_env.control.kernel_cache import compile_kernel
from hybrid_env.scene.contacts import CONTACT_CATEGORIES

ENVIRONMENT = CONTACT_CATEGORIES.index("environment")
"""The robot–environment contact category, whose force stretches are audited."""
Dispatcher = numba.core.registry.CPUDispatcher


def substep_facts(
    warnings: np.ndarray,
    bad_state: np.ndarray,
    geom: np.ndarray,
    efc_address: np.ndarray,
    efc_force: np.ndarray,
    robot: np.ndarray,
    category: np.ndarray,
    step_peaks: np.ndarray,
    episode_peaks: np.ndarray,
    qvel: np.ndarray,
    dof_address: np.ndarray,
    speed_limit: np.ndarray,
    speed_ratio: np.ndarray,
    stretch: np.ndarray,
) -> bool:
    """After a physics step: raise the peak forces by the robot's current contacts, audit the
    joint speeds and the robot–environment force, and say whether MuJoCo warned of a bad state.

    Args:
        warnings: ``MjData.warning.number``, the warning counters.
        bad_state: the indices of the bad-qacc, bad-qpos and bad-qvel warnings in them.
        geom: ``MjData.contact.geom``, the geom pair of every current contact, (ncon, 2).
        efc_address: ``MjData.contact.efc_address``, each contact's first constraint row, or
            −1 for an excluded contact, (ncon,).
        efc_force: ``MjData.efc_force``, the constraint forces (N for a contact's normal row).
        robot: whether each geom of the model is an arm or gripper geom, (ngeom,).
        category: each geom's contact category as the robot's partner, (ngeom,).
        step_peaks: the peak normal force per category (N), raised in place.
        episode_peaks: the same over the episode, raised in place.
        qvel: ``MjData.qvel`` (rad/s for the arm's hinge joints).
        dof_address: the arm joints' dof addresses, (n,).
        speed_limit: the arm joints' speed limits (rad/s), (n,).
        speed_ratio: the largest |q̇| / limit per arm joint, raised in place (a NaN speed
            propagates).
        stretch: (physics step (s), robot–environment force limit (N), the current stretch of
            steps above the limit (s), the longest such stretch (s)); the last two updated in
            place: a step whose largest robot–environment force exceeds the limit adds its
            duration to the current stretch, any other ends it.

    Returns:
        Whether a bad-qpos, bad-qvel or bad-qacc warning was counted.
    """
    environment = 0.0
    for c in range(geom.shape[0]):
        first, second = geom[c, 0], geom[c, 1]
        address = efc_address[c]
        if address < 0 or not (robot[first] or robot[second]):
            continue
        other = second if robot[first] else first
        k = category[other]
        normal = abs(efc_force[address])
        if normal > step_peaks[k] or normal != normal:
            step_peaks[k] = normal
        if normal > episode_peaks[k] or normal != normal:
            episode_peaks[k] = normal
        if k == ENVIRONMENT and normal > environment:
            environment = normal
    if environment > stretch[1]:
        stretch[2] += stretch[0]
        if stretch[2] > stretch[3]:
            stretch[3] = stretch[2]
    else:
        stretch[2] = 0.0
    for i in range(dof_address.shape[0]):
        ratio = abs(qvel[dof_address[i]]) / speed_limit[i]
        if ratio > speed_ratio[i] or ratio != ratio:
            speed_ratio[i] = ratio
    bad = False
    for w in bad_state:
        bad |= warnings[w] != 0
    return bad


def torque_reached(tau: np.ndarray, limit: np.ndarray) -> bool:
    """Whether any ``|tau[i]| >= limit[i]`` (N·m)."""
    reached = False
    for i in range(tau.shape[0]):
        reached |= abs(tau[i]) >= limit[i]
    return reached


SUBSTEP_SIGNATURE = (
    "boolean(int32[:], int64[::1], int32[:, :], int32[:], float64[::1], boolean[::1], "
    "int64[::1], float64[::1], float64[::1], float64[::1], int64[::1], float64[::1], "
    "float64[::1], float64[::1])"
)
"""The signature of :func:`substep_facts`: MuJoCo's arrays as its bindings hand them out
(strided views into ``mjContact`` records)."""
TORQUE_SIGNATURE = "boolean(float64[::1], float64[::1])"
"""The signature of :func:`torque_reached`."""


@functools.cache
def monitor_kernels() -> tuple[Dispatcher, Dispatcher]:
    """The compiled :func:`substep_facts` and :func:`torque_reached`, loaded from the kernel
    cache or compiled once (:func:`hybrid_env.control.kernel_cache.compile_kernel`)."""
    return (
        compile_kernel(substep_facts, SUBSTEP_SIGNATURE),
        compile_kernel(torque_reached, TORQUE_SIGNATURE),
    )
