"""Robot-agnostic discrete Cartesian dynamic movement primitives (numpy; torch in ``batch``).

Units and conventions throughout: metres, radians, seconds; quaternions w-x-y-z; poses in the
world frame. :class:`CartesianDMP` fits, rolls out, runs online and stores a DMP; the batched
differentiable integrator is :func:`skills.dmp.batch.batch_rollout` (imports torch, so it is not
imported here).
"""

from skills.dmp.canonical import CanonicalSystem, DMPError, PhaseBasis
from skills.dmp.cartesian import CartesianDMP
from skills.dmp.online import CartesianDMPState
from skills.dmp.position import Formulation, Gains

__all__ = [
    "CanonicalSystem",
    "CartesianDMP",
    "CartesianDMPState",
    "DMPError",
    "Formulation",
    "Gains",
    "PhaseBasis",
]
