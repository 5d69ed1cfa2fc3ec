"""The file format of a Cartesian DMP: npz arrays plus a versioned JSON header.

:func:`header`, :func:`save` and :func:`load` are the methods :meth:`CartesianDMP.header`,
:meth:`CartesianDMP.save` and :meth:`CartesianDMP.load` of
:class:`skills.dmp.cartesian.CartesianDMP`. A file holds the arrays ``weights`` (6, n_basis),
``start_position`` (3,) and ``goal_position`` (3,) in metres, ``start_quaternion`` (4,) and
``goal_quaternion`` (4,) as w-x-y-z, all in the world frame, and the header (the array
``header``) with ``kind``, ``version``, the gains, ``tau`` (s), the formulation, the basis overlap
and the units, frame and quaternion order (its schema: :class:`DMPHeader`). :func:`load`
validates every field and names the file, the field and the expected value when one is wrong.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Annotated, Any, Literal

from pydantic import Field

from skills.dmp.arguments import N_DIMS
from skills.dmp.canonical import DMPError
from skills.dmp.position import Formulation
from skills.errors import FileFormatError
from skills.fileio import read_header, read_npz, write_npz
from skills.schema import BY_VALUE, StrictModel, exactly, validate

if TYPE_CHECKING:
    from skills.dmp.cartesian import CartesianDMP

FILE_KIND = "cartesian_dmp"
FILE_VERSION = 1
UNITS = {"position": "m", "time": "s"}
FRAME = "world"
QUATERNION_ORDER = "wxyz"

PositiveNumber = Annotated[float, Field(gt=0, allow_inf_nan=False)]
"""A finite number > 0 (a gain, or a time in seconds)."""


class DMPHeader(StrictModel, frozen=True):
    """The schema of a file's header: kind and version, the gains, ``tau`` (s), the formulation,
    the basis overlap (in (0, 1)), and the units, frame and quaternion order, which are this
    module's."""

    kind: Literal[FILE_KIND]
    version: Literal[FILE_VERSION]
    n_basis: int = Field(ge=1)
    alpha: PositiveNumber
    beta: PositiveNumber
    alpha_x: PositiveNumber
    tau: PositiveNumber
    formulation: Annotated[Formulation, BY_VALUE]
    basis_overlap: float = Field(gt=0, lt=1, allow_inf_nan=False)
    units: exactly(UNITS)
    frame: Literal[FRAME]
    quaternion_order: Literal[QUATERNION_ORDER]


def header(self: CartesianDMP) -> dict[str, Any]:
    """The JSON header stored in the npz file."""
    return {
        "kind": FILE_KIND,
        "version": FILE_VERSION,
        "n_basis": self.n_basis,
        "alpha": self.alpha,
        "beta": self.beta,
        "alpha_x": self.alpha_x,
        "tau": self.tau,
        "formulation": self.formulation.value,
        "basis_overlap": self.basis_overlap,
        "units": dict(UNITS),
        "frame": FRAME,
        "quaternion_order": QUATERNION_ORDER,
    }


def save(self: CartesianDMP, path: str | os.PathLike[str]) -> None:
    """Write the DMP atomically as npz: arrays plus the JSON header in the array ``header``."""
    arrays = {
        "weights": self._weights,
        "start_position": self._start_position,
        "start_quaternion": self._start_quaternion,
        "goal_position": self._goal_position,
        "goal_quaternion": self._goal_quaternion,
    }
    write_npz(path, self.header(), arrays)


def load(cls: type[CartesianDMP], path: str | os.PathLike[str]) -> CartesianDMP:
    """Read a file written by :meth:`save`, validating every field.

    Raises:
        FileFormatError: for a corrupt or foreign file, naming the file, the field and the
            expected value.
    """
    arrays = read_npz(path, FILE_KIND)
    header = validate(DMPHeader, read_header(arrays, path), path, FileFormatError)
    shapes = {
        "weights": (N_DIMS, header.n_basis),
        "start_position": (3,),
        "start_quaternion": (4,),
        "goal_position": (3,),
        "goal_quaternion": (4,),
    }
    for name, shape in shapes.items():
        if name not in arrays:
            raise FileFormatError(f"{path}: missing array {name!r} (expected shape {shape})")
        if arrays[name].shape != shape or arrays[name].dtype.kind != "f":
            raise FileFormatError(
                f"{path}: array {name!r} has shape {arrays[name].shape} and dtype "
                f"{arrays[name].dtype}, expected float of shape {shape}"
            )
    try:
        return cls(
            arrays["weights"],
            arrays["start_position"],
            arrays["start_quaternion"],
            arrays["goal_position"],
            arrays["goal_quaternion"],
            header.tau,
            alpha=header.alpha,
            beta=header.beta,
            alpha_x=header.alpha_x,
            formulation=header.formulation,
            basis_overlap=header.basis_overlap,
        )
    except DMPError as exc:
        raise FileFormatError(f"{path}: {exc}") from exc
