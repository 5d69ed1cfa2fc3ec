"""Batched, differentiable rollouts of a Cartesian DMP in torch.

``B`` weight sets (the parameter layout of :class:`skills.dmp.cartesian.CartesianDMP`: (B, 6,
n_basis) or flat (B, 6 n_basis)) give ``B`` trajectories in one pass. The forcing terms of all
steps are one matrix product; the semi-implicit Euler recursion of :mod:`skills.dmp.position`
and :mod:`skills.dmp.orientation` then runs over time with every operation vectorised over the
batch. The result is differentiable with respect to the weights (and to start and goal poses
given as tensors), in float64 or float32, on any torch device.

Inside the loop vectors are stored component-major, (3, B), and quaternions as a scalar row
(1, B) with a vector block (3, B), so that every elementwise operation runs over B contiguous
values with few operator calls per step. The quaternion maps use ``|v| = sqrt(v·v + tiny)``
so that gradients stay finite at zero rotation; this changes results by far less than float64
rounding.
"""

from __future__ import annotations

import numpy as np
import torch
from numpy.typing import ArrayLike

from skills.dmp.arguments import N_DIMS
from skills.dmp.canonical import DMPError, check_positive
from skills.dmp.cartesian import CartesianDMP
from skills.dmp.position import forcing_offset, forcing_scale

TensorLike = torch.Tensor | ArrayLike


Quaternion = tuple[torch.Tensor, torch.Tensor]
"""A batch of quaternions as its scalar part (1, B) and vector part (3, B)."""


def _split(q: torch.Tensor) -> Quaternion:
    return q[:1], q[1:]


def _conjugate(q: Quaternion) -> Quaternion:
    return q[0], -q[1]


def _multiply(a: Quaternion, b: Quaternion) -> Quaternion:
    """Hamilton product ``a ⊗ b = (a₀ b₀ - a·b, a₀ b + b₀ a + a × b)``.

    Every operand is a block of rows of B contiguous values, and no temporary grows beyond
    (3, B): a 16-row outer product would cross the allocator's mmap threshold near B = 1000.
    """
    (a0, av), (b0, bv) = a, b
    scalar = a0 * b0 - (av * bv).sum(dim=0, keepdim=True)
    vector = torch.addcmul(torch.addcmul(torch.linalg.cross(av, bv, dim=0), a0, bv), b0, av)
    return scalar, vector


def _safe_norm(v: torch.Tensor, tiny: float) -> torch.Tensor:
    """``sqrt(v·v + tiny)`` over the rows of (3, B), shape (1, B): finite gradient at zero."""
    return torch.sqrt((v * v).sum(dim=0, keepdim=True) + tiny)


def _rotation_vector(q: Quaternion, tiny: float) -> torch.Tensor:
    """``2 log(q)`` of unit quaternions: shortest-rotation vectors (3, B), rad."""
    w, v = q
    norm = _safe_norm(v, tiny)
    return torch.copysign(2.0 * torch.atan2(norm, w.abs()) / norm, w) * v


def _exp(u: torch.Tensor, tiny: float) -> Quaternion:
    """``exp(u)`` of half-angle vectors (3, B) as unit quaternions."""
    norm = _safe_norm(u, tiny)
    return torch.cos(norm), torch.sin(norm) / norm * u


def _as_columns(
    name: str, value: TensorLike, size: int, batch: int, dtype: torch.dtype, device: torch.device
) -> torch.Tensor:
    """A component-major (size, batch) tensor from a (size,) or (batch, size) input."""
    tensor = torch.as_tensor(value, dtype=dtype, device=device)
    if tensor.shape not in {(size,), (batch, size)}:
        raise DMPError(
            f"{name} must have shape ({size},) or ({batch}, {size}), got {tuple(tensor.shape)}"
        )
    if not bool(torch.isfinite(tensor).all()):
        raise DMPError(f"{name} must be finite")
    return tensor.expand(batch, size).T


def _weights(
    weights: TensorLike, n_basis: int, dtype: torch.dtype, device: torch.device
) -> torch.Tensor:
    """Weights as a (B, 6, n_basis) tensor, checked."""
    w = torch.as_tensor(weights, dtype=dtype, device=device)
    if w.ndim == 2 and w.shape[1] == N_DIMS * n_basis:
        w = w.reshape(w.shape[0], N_DIMS, n_basis)
    if w.ndim != 3 or w.shape[1:] != (N_DIMS, n_basis):
        raise DMPError(
            f"weights must have shape (B, 6, {n_basis}) or (B, {N_DIMS * n_basis}), "
            f"got {tuple(w.shape)}"
        )
    if not bool(torch.isfinite(w).all()):
        raise DMPError("weights must be finite")
    return w


def batch_rollout(
    dmp: CartesianDMP,
    weights: TensorLike,
    dt: float,
    *,
    start_position: TensorLike | None = None,
    start_quaternion: TensorLike | None = None,
    goal_position: TensorLike | None = None,
    goal_quaternion: TensorLike | None = None,
    tau: float | None = None,
    duration: float | None = None,
    dtype: torch.dtype | None = None,
    device: torch.device | str | None = None,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Roll out ``B`` weight sets of ``dmp`` open loop from rest, as :meth:`CartesianDMP.rollout`.

    Args:
        dmp: supplies gains, basis, formulation and the demonstrated start, goal and ``τ``.
        weights: (B, 6, n_basis) or (B, 6 n_basis), rows x, y, z, rx, ry, rz.
        dt: integration and sampling step (s).
        start_position: (3,) or (B, 3), m; None: the demonstrated start.
        start_quaternion: (4,) or (B, 4), unit, w-x-y-z; None: the demonstrated start.
        goal_position: (3,) or (B, 3), m; None: the demonstrated goal.
        goal_quaternion: (4,) or (B, 4), unit, w-x-y-z; None: the demonstrated goal.
        tau: temporal scaling (s); None: the demonstrated duration.
        duration: how long to integrate (s); None: ``tau``.
        dtype: torch.float64 or torch.float32; None: that of a floating-point ``weights``
            tensor, else float64.
        device: None: that of a ``weights`` tensor, else the CPU.

    Returns:
        ``(times (T,), positions (B, T, 3), quaternions (B, T, 4))``, world frame.

    Raises:
        DMPError: for invalid shapes, non-finite values or a non-positive ``dt`` or ``tau``.
    """
    is_tensor = isinstance(weights, torch.Tensor)
    if dtype is None:
        dtype = weights.dtype if is_tensor and weights.is_floating_point() else torch.float64
    if dtype not in {torch.float64, torch.float32}:
        raise DMPError(f"dtype must be torch.float64 or torch.float32, got {dtype}")
    if device is None:
        device = weights.device if is_tensor else torch.device("cpu")
    device = torch.device(device)
    w = _weights(weights, dmp.n_basis, dtype, device)
    batch = w.shape[0]

    dt = check_positive("dt", dt, "s")
    tau = dmp.tau if tau is None else check_positive("tau", tau, "s")
    duration = tau if duration is None else check_positive("duration", duration, "s")
    n_steps = max(1, round(duration / dt))
    times = dt * np.arange(n_steps + 1)
    phase_np = dmp.canonical.phase(times[:-1], tau)
    basis = torch.as_tensor(dmp.basis(phase_np), dtype=dtype, device=device)

    def columns(name: str, value: TensorLike | None, default: np.ndarray) -> torch.Tensor:
        chosen = default if value is None else value
        return _as_columns(name, chosen, len(default), batch, dtype, device)

    start_p = columns("start_position", start_position, dmp.start_position)
    start_q = columns("start_quaternion", start_quaternion, dmp.start_quaternion)
    goal_p = columns("goal_position", goal_position, dmp.goal_position)
    goal_q = columns("goal_quaternion", goal_quaternion, dmp.goal_quaternion)

    tiny = torch.finfo(dtype).tiny
    goal = _split(goal_q)
    remaining = _multiply(goal, _conjugate(_split(start_q)))
    start_error = torch.cat((goal_p - start_p, _rotation_vector(remaining, tiny)))

    # Semi-implicit Euler with u = s f - o x folded into the update v <- keep v + c_e e + c (u):
    # the scale s goes into the weights, so one matrix product gives c s f for every step.
    gains = dmp.gains
    step_gain = dt / tau**2
    scale = forcing_scale(dmp.formulation, gains, start_error) * step_gain
    offset = forcing_offset(dmp.formulation, gains, start_error) * step_gain
    scaled = w * scale.T[:, :, None]
    inputs = (basis @ scaled.permute(2, 1, 0).reshape(dmp.n_basis, -1)).reshape(
        n_steps, N_DIMS, batch
    )
    # unbind once: indexing per step would make backward allocate a full-size gradient per step.
    step_inputs = inputs.unbind(0)
    keep = 1.0 - dt * gains.damping / tau
    gain_error = gains.stiffness * step_gain

    position = start_p
    velocity = torch.zeros(N_DIMS, batch, dtype=dtype, device=device)
    positions = [position]
    quaternions = [start_q]
    for step_input, x in zip(step_inputs, phase_np.tolist(), strict=True):
        error = torch.cat((goal_p - position, _rotation_vector(remaining, tiny)))
        velocity = (
            torch.add(step_input, error, alpha=gain_error)
            .add(velocity, alpha=keep)
            .add(offset, alpha=-x)
        )
        position = torch.add(position, velocity[:3], alpha=dt)
        remaining = _multiply(remaining, _exp(velocity[3:] * (-0.5 * dt), tiny))
        positions.append(position)
        quaternions.append(torch.cat(_multiply(_conjugate(remaining), goal)))
    return (
        torch.as_tensor(times, dtype=dtype, device=device),
        torch.stack(positions).permute(2, 0, 1),
        torch.stack(quaternions).permute(2, 0, 1),
    )
