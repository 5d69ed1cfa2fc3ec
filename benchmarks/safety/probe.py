"""What the fault-injection benchmark measures in every 1 ms physics step, from the simulator's
truth (never seen by the robot), beyond the env's own audit against the safety limits
(:attr:`~hybrid_env.envs.assembly.IiwaBlockAssemblyEnv.limit_audit`: joint speeds, stretches of
robot–environment force): robot contact forces by category, the first contact of each
category, the person's transient and quasi-static forces, the external-torque estimate against
its threshold, and an external push to inject.

:class:`ProbedEnv` is the low-level env with a :class:`Probe` called around each physics step;
everything the robot and its safety controller do is the env's own.

Units: s, N; forces in the world frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hybrid_env.envs.arguments import safety_config
from hybrid_env.envs.assembly import IiwaBlockAssemblyEnv
from hybrid_env.scene.contacts import CONTACT_CATEGORIES, ContactCategories

SAFETY_PROFILE = "default"
"""The safety profile every scenario's env runs (``configs/safety/default.yaml``)."""
TRANSIENT_WINDOW = 0.5
"""Time (s) after the first robot–person contact within which a contact counts as transient
(ISO/TS 15066 5.5.5.4: a transient contact lasts under 0.5 s); later, quasi-static."""


@dataclass(frozen=True)
class Push:
    """An external force on one body for a while (``xfrc_applied``).

    Attributes:
        body: the body's name, e.g. ``"robot/link4"``.
        force: (3,) N, world frame, at the body's centre of mass.
        start: when it begins (s of simulated time).
        duration: how long it lasts (s).
    """

    body: str
    force: tuple[float, float, float]
    start: float
    duration: float


class Probe:
    """The per-step measurements of an episode (see the module documentation).

    Args:
        env: the env whose physics steps it watches.
        push: an external force to apply, or None.

    Attributes:
        peak: the largest robot contact normal force (N) per category
            (:data:`~hybrid_env.scene.contacts.CONTACT_CATEGORIES` order).
        first_contact: simulated time (s) of each category's first contact (NaN: none).
        person_transient: the largest robot–person force (N) within :data:`TRANSIENT_WINDOW`
            of the first robot–person contact.
        person_quasi_static: the largest robot–person force (N) after that window.
        external_ratio: the largest ratio of the safety controller's external-torque estimate
            to its collision threshold (1: detection) over the joints, while it runs.
    """

    def __init__(self, env: IiwaBlockAssemblyEnv, push: Push | None = None) -> None:
        self._env = env
        self._categories = ContactCategories(env.scene)
        self._push = push
        self._push_body = -1 if push is None else env.model.body(push.body).id
        n = len(CONTACT_CATEGORIES)
        self._person = CONTACT_CATEGORIES.index("person")
        self.peak = np.zeros(n)
        self.first_contact = np.full(n, np.nan)
        self.person_transient = 0.0
        self.person_quasi_static = 0.0
        self.external_ratio = 0.0
        config = safety_config(SAFETY_PROFILE)
        assert config is not None
        self._threshold = np.array(config.collision.joint_torque)

    def before_substep(self) -> None:
        """Apply the push while it lasts."""
        if self._push is None:
            return
        push, data = self._push, self._env.data
        active = push.start <= data.time < push.start + push.duration
        data.xfrc_applied[self._push_body, :3] = push.force if active else 0.0

    def after_substep(self) -> None:
        """Record the contact forces and the external-torque ratio of the step just taken."""
        env = self._env
        data = env.data
        forces = self._categories.peak_forces(data)
        np.maximum(self.peak, forces, out=self.peak)
        touching = (forces > 0.0) & np.isnan(self.first_contact)
        self.first_contact[touching] = data.time
        first = self.first_contact[self._person]
        if forces[self._person] > 0.0:
            if data.time - first <= TRANSIENT_WINDOW:
                self.person_transient = max(self.person_transient, float(forces[self._person]))
            else:
                self.person_quasi_static = max(
                    self.person_quasi_static, float(forces[self._person])
                )
        estimate = env.safety.estimate
        if estimate is not None and env.safety.stop is None:
            ratio = float(np.max(np.abs(estimate.tau_ext) / self._threshold))
            self.external_ratio = max(self.external_ratio, ratio)

    def first(self, category: str) -> float:
        """Simulated time (s) of the first robot contact of ``category`` (NaN: none)."""
        return float(self.first_contact[CONTACT_CATEGORIES.index(category)])


class ProbedEnv(IiwaBlockAssemblyEnv):
    """The low-level env with a :class:`Probe` around each physics step (``probe``; None: the
    env as it is)."""

    probe: Probe | None = None

    def before_substep(self) -> None:
        """The probe's push, then the env's controller and safety torques."""
        if self.probe is not None:
            self.probe.before_substep()
        super().before_substep()

    def after_substep(self) -> None:
        """The env's safety monitoring and bookkeeping, then the probe's measurements."""
        super().after_substep()
        if self.probe is not None:
            self.probe.after_substep()
