"""The file format of a Cartesian DMP: npz arrays plus a versioned JSON header.

:func:`header`, :func:`save` and :func:`load` are the methods :meth:`CartesianDMP.header`,
:meth:`CartesianDMP.save` and :meth:`CartesianDMP.load` of
:class:`skills.dmp.cartesian.CartesianDMP`. A file holds the arrays ``weights`` (6, n_basis),
``start_position`` (3,) and ``goal_position`` (3,) in metres, ``start_quaternion`` (4,) and
``goal_quaternion`` (4,) as w-x-y-z, all in the world frame, and the header (the array
``header``) with ``kind``, ``version``, the gains, ``tau`` (s), the formulation, the basis overlap
and the units, frame and quaternion order. :func:`load` validates every field and names the file,
the field and the expected value when one is wrong.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from skills.dmp.arguments import N_DIMS
from skills.dmp.canonical import DMPError
from skills.dmp.position import Formulation
from skills.errors import FileFormatError
from skills.fileio import check_version, read_header, read_npz, require_field, write_npz

if TYPE_CHECKING:
    from skills.dmp.cartesian import CartesianDMP

FILE_KIND = "cartesian_dmp"
FILE_VERSION = 1
UNITS = {"position": "m", "time": "s"}
FRAME = "world"
QUATERNION_ORDER = "wxyz"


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
    header = read_header(arrays, path)
    check_version(header, path, FILE_VERSION, FILE_KIND)
    n_basis = _header_field(
        header, "n_basis", path, "an integer >= 1", lambda v: type(v) is int and v >= 1
    )
    numbers = {
        name: _header_field(header, name, path, "a number > 0", _is_positive)
        for name in ("alpha", "beta", "alpha_x", "tau")
    }
    overlap = _header_field(
        header,
        "basis_overlap",
        path,
        "a number in (0, 1)",
        lambda v: _is_number(v) and 0 < v < 1,
    )
    formulation = _header_field(
        header,
        "formulation",
        path,
        " or ".join(repr(f.value) for f in Formulation),
        lambda v: v in {f.value for f in Formulation},
    )
    _header_field(header, "units", path, repr(UNITS), lambda v: v == UNITS)
    _header_field(header, "frame", path, repr(FRAME), lambda v: v == FRAME)
    _header_field(
        header,
        "quaternion_order",
        path,
        repr(QUATERNION_ORDER),
        lambda v: v == QUATERNION_ORDER,
    )
    shapes = {
        "weights": (N_DIMS, n_basis),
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
            numbers["tau"],
            alpha=numbers["alpha"],
            beta=numbers["beta"],
            alpha_x=numbers["alpha_x"],
            formulation=formulation,
            basis_overlap=overlap,
        )
    except DMPError as exc:
        raise FileFormatError(f"{path}: {exc}") from exc


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and np.isfinite(value)


def _is_positive(value: Any) -> bool:
    return _is_number(value) and value > 0


def _header_field(
    header: Mapping[str, Any],
    name: str,
    path: str | os.PathLike[str],
    expected: str,
    accept: Callable[[Any], bool],
) -> Any:
    value = require_field(header, name, path, expected)
    if not accept(value):
        raise FileFormatError(f"{path}: field {name!r} is {value!r}, expected {expected}")
    return value
