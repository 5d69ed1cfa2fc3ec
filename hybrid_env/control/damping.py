"""Damping designs of the impedance controllers and the modal damping of the Cartesian one.

Damping ``D`` from the damping ratios ``ζ`` (option ``damping``):

* ``"unit"``: :math:`D = \\mathrm{diag}(2ζ_i\\sqrt{K_i})`, the design of the published
  controller (Mayr and Salt-Ducaju, JOSS 2024). It is critically damped for a unit task-space
  mass only; the iiwa's translational task inertia is several kg, so ``ζ = 1`` is underdamped.
* ``"inertia"``: modal damping on the task-space inertia
  :math:`Λ = (J M^{-1} J^T)^{-1}`. With the generalised eigenvectors ``Φ`` of
  :math:`K φ = λ Λ φ` (:math:`Φ^TΛΦ = 1`, :math:`Φ^T K Φ = \\mathrm{diag}(λ)`),
  :math:`D_1 = 2\\,ΛΦ\\,\\mathrm{diag}(\\sqrt{λ})\\,Φ^TΛ` damps every mode of
  :math:`Λ\\ddot x + D\\dot x + K x = 0` critically, and
  :math:`D = \\mathrm{diag}(\\sqrt{ζ})\\,D_1\\,\\mathrm{diag}(\\sqrt{ζ})`: exact damping ratio ``ζ``
  for uniform ratios, an axis scaling otherwise; symmetric positive semi-definite always. It is
  evaluated in the closed form :math:`D_1 = 2K^{1/2}B^{-1/2}K^{1/2}`,
  :math:`B = K^{1/2}JM^{-1}J^TK^{1/2}` (one 6×6 symmetric eigendecomposition, no ``Λ``). This
  is what makes ``ζ`` mean what it says, hence the default; with ``"unit"`` a 5 cm step at
  1000 N/m overshoots by about 25 %.

The joint impedance controller uses the same two names per joint (see
:mod:`hybrid_env.control.joint`). Units: N/m and N·m/rad for ``K``, N·s/m and N·m·s/rad for
``D``; task-space quantities in world axes at the TCP point.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from scipy.linalg import lapack

from hybrid_env.control.errors import ControlError

DampingDesign = Literal["unit", "inertia"]
DAMPING_DESIGNS: tuple[str, ...] = ("unit", "inertia")
REGULARISATION = 1e-6
"""Added to J M⁻¹ Jᵀ, J Jᵀ and the eigenvalues of K^½ J M⁻¹ Jᵀ K^½ before inversion."""


def modal_damping(
    inverse_inertia: np.ndarray,
    outer: np.ndarray,
    scale: np.ndarray,
    velocity_error: np.ndarray,
) -> np.ndarray:
    """The damping force ``D (ẋ_ref − ẋ)`` of the ``"inertia"`` design (N, N·m).

    With :math:`A = Λ^{-1} = J M^{-1} J^T` and :math:`B = K^{1/2} A K^{1/2}`,
    :math:`D_1 = 2 K^{1/2} B^{-1/2} K^{1/2}` (the modal design in closed form, no ``Λ``
    needed), so :math:`D = \\mathrm{diag}(\\sqrt{ζ}) D_1 \\mathrm{diag}(\\sqrt{ζ})
    = S B^{-1/2} S` with :math:`S = \\mathrm{diag}(\\sqrt{2ζK})`.

    Args:
        inverse_inertia: ``A`` (6, 6), the inverse task-space inertia (m/(N·s²) and rad/(N·m·s²)).
        outer: :math:`K^{1/2} (K^{1/2})^T` (6, 6), the outer product of the stiffness roots.
        scale: the diagonal of ``S`` (6,).
        velocity_error: ``ẋ_ref − ẋ`` (6,): m/s then rad/s, world axes.

    Raises:
        ControlError: the eigendecomposition failed (a non-finite state).
    """
    eigenvalues, vectors, info = lapack.dsyev(inverse_inertia * outer)
    if info != 0:
        raise ControlError(f"the damping design failed (info {info}); the state is not finite")
    eigenvalues += REGULARISATION
    modal = vectors.T @ (scale * velocity_error)
    modal /= np.sqrt(eigenvalues)
    return scale * (vectors @ modal)
