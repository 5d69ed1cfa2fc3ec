"""MuJoCo's ``mj_step`` and ``mjData``'s contact fields, for compiled (numba) code.

A numba kernel steps the simulation through :func:`mj_step`: the ``mj_step`` of the
``libmujoco`` that the ``mujoco`` package loaded, bound by its symbol name
(``llvmlite.binding.load_library_permanently`` and ``numba.types.ExternalFunction``; a
``ctypes`` function pointer would silently keep numba from caching the kernel). The model and
the data are passed as their addresses (``MjModel._address``, ``MjData._address``).

The contacts and constraint forces live in ``mjData``'s arena, which ``mj_step`` refills, so a
kernel reads them through the struct's fields, not through numpy views taken before the step:
:func:`contact_count` and :func:`constraint_count` (``ncon``, ``nefc``), :func:`contact_fields`
(the geom pairs and ``efc_address`` of every contact) and :func:`constraint_forces`
(``efc_force``). Their byte offsets (:class:`DataLayout`) follow from the C layout of MuJoCo's
own struct declarations (:mod:`mujoco.introspect`, laid out by :mod:`ctypes`) and are checked
against the Python bindings on a small model with contacts (:func:`data_layout`).

Unlike the bindings' ``mujoco.mj_step``, a call from a kernel does not turn a MuJoCo error into
``mujoco.FatalError``: MuJoCo's default handler prints it and ends the process. ``mj_step``
raises none for a valid model short of running out of its stack (warnings, e.g. a bad
acceleration, are counted in ``mjData.warning`` as usual).
"""

from __future__ import annotations

import ctypes
import functools
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numba
import numpy as np
from llvmlite import binding
from mujoco.introspect import ast_nodes, structs
from numba.core import cgutils, types
from numba.extending import intrinsic

from hybrid_env.errors import HybridEnvError


class NativeMujocoError(HybridEnvError, RuntimeError):
    """libmujoco or its struct layout is not usable from compiled code (the message says why);
    the env then steps the physics through the Python bindings."""


_C_TYPES: dict[str, type] = {
    "int": ctypes.c_int,
    "unsigned int": ctypes.c_uint,
    "mjtNum": ctypes.c_double,
    "double": ctypes.c_double,
    "float": ctypes.c_float,
    "mjtSize": ctypes.c_uint64,
    "size_t": ctypes.c_size_t,
    "uintptr_t": ctypes.c_size_t,
    "mjtBool": ctypes.c_ubyte,
    "mjtByte": ctypes.c_ubyte,
    "char": ctypes.c_char,
}
"""The C types of MuJoCo's struct declarations that precede the fields read here."""

_PROBE_XML = """
<mujoco>
  <worldbody>
    <geom type="plane" size="1 1 0.1"/>
    <body pos="0 0 0.05"><freejoint/><geom type="box" size="0.1 0.1 0.1"/></body>
  </worldbody>
</mujoco>
"""
"""A box sunk into a plane: four contacts after ``mj_forward``, to check the layout on."""


def _c_type(declared: ast_nodes.ValueType | ast_nodes.PointerType | ast_nodes.ArrayType) -> type:
    """The :mod:`ctypes` type of a field declared in :mod:`mujoco.introspect`."""
    if isinstance(declared, ast_nodes.PointerType):
        return ctypes.c_void_p
    if isinstance(declared, ast_nodes.ArrayType):
        return _c_type(declared.inner_type) * int(np.prod(declared.extents))
    if declared.name in _C_TYPES:
        return _C_TYPES[declared.name]
    if declared.name in structs.STRUCTS:
        return _c_struct(declared.name, None)
    raise NativeMujocoError(f"no C type known for the field type {declared.name!r}")


@functools.cache
def _c_struct(name: str, last: str | None) -> type[ctypes.Structure]:
    """MuJoCo's struct ``name`` as a :class:`ctypes.Structure`, up to and including its field
    ``last`` (all of it for ``None``)."""
    fields = []
    for field in structs.STRUCTS[name].fields:
        if not isinstance(field, ast_nodes.StructFieldDecl):
            raise NativeMujocoError(f"{name}.{getattr(field, 'name', '?')} is not a plain field")
        fields.append((field.name, _c_type(field.type)))
        if field.name == last:
            break
    return type(name, (ctypes.Structure,), {"_fields_": fields})


@dataclass(frozen=True)
class DataLayout:
    """Byte offsets of the ``mjData`` fields a kernel reads, and of ``mjContact``'s.

    Attributes:
        ncon: ``mjData.ncon`` (int).
        nefc: ``mjData.nefc`` (int).
        contact: ``mjData.contact`` (pointer to the ``mjContact`` records).
        efc_force: ``mjData.efc_force`` (pointer to float64).
        contact_size: ``sizeof(mjContact)``.
        geom: ``mjContact.geom`` (two ints).
        efc_address: ``mjContact.efc_address`` (int).
    """

    ncon: int
    nefc: int
    contact: int
    efc_force: int
    contact_size: int
    geom: int
    efc_address: int

    def as_array(self) -> np.ndarray:
        """The offsets as an int64 array in the order of the attributes, for a kernel."""
        return np.array(
            [
                self.ncon,
                self.nefc,
                self.contact,
                self.efc_force,
                self.contact_size,
                self.geom,
                self.efc_address,
            ],
            dtype=np.int64,
        )


def _check_layout(layout: DataLayout) -> None:
    """Compare ``layout`` with what the bindings show of a probe model with contacts.

    Raises:
        NativeMujocoError: a field read through ``layout`` differs from the bindings' value.
    """
    model = mujoco.MjModel.from_xml_string(_PROBE_XML)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    base = data._address
    ncon = ctypes.c_int.from_address(base + layout.ncon).value
    nefc = ctypes.c_int.from_address(base + layout.nefc).value
    contact = ctypes.c_void_p.from_address(base + layout.contact).value
    efc_force = ctypes.c_void_p.from_address(base + layout.efc_force).value
    seen = {
        "ncon": (ncon, data.ncon),
        "nefc": (nefc, data.nefc),
        "contact": (contact, data.contact.dist.ctypes.data),
        "efc_force": (efc_force, data.efc_force.ctypes.data),
        "contact_size": (layout.contact_size, data.contact.geom.strides[0]),
        "geom": (contact + layout.geom if contact else None, data.contact.geom.ctypes.data),
        "efc_address": (
            contact + layout.efc_address if contact else None,
            data.contact.efc_address.ctypes.data,
        ),
    }
    wrong = {name: values for name, values in seen.items() if values[0] != values[1]}
    if data.ncon == 0 or data.nefc == 0 or wrong:
        raise NativeMujocoError(
            f"mjData's layout from mujoco.introspect does not match libmujoco {mujoco.__version__}"
            f" (field: (read, expected)): {wrong or 'the probe model has no contacts'}"
        )


@functools.cache
def data_layout() -> DataLayout:
    """The checked :class:`DataLayout` of the loaded libmujoco, computed once.

    Raises:
        NativeMujocoError: MuJoCo's declarations cannot be laid out, or the result does not
            match the bindings.
    """
    data_struct = _c_struct("mjData", "efc_force")
    contact_struct = _c_struct("mjContact", None)
    layout = DataLayout(
        ncon=data_struct.ncon.offset,
        nefc=data_struct.nefc.offset,
        contact=data_struct.contact.offset,
        efc_force=data_struct.efc_force.offset,
        contact_size=ctypes.sizeof(contact_struct),
        geom=contact_struct.geom.offset,
        efc_address=contact_struct.efc_address.offset,
    )
    _check_layout(layout)
    return layout


@functools.cache
def load_libmujoco() -> Path:
    """Make the ``mujoco`` package's libmujoco's symbols visible to compiled code (once) and
    return its path.

    Raises:
        NativeMujocoError: the package holds no libmujoco.
    """
    folder = Path(mujoco.__file__).parent
    found = sorted(folder.glob("libmujoco.so*")) + sorted(folder.glob("libmujoco*.dylib"))
    if not found:
        raise NativeMujocoError(f"no libmujoco shared library in {folder}")
    binding.load_library_permanently(str(found[0]))
    return found[0]


@intrinsic
def _pointer(typingctx: object, address: types.Integer) -> tuple[object, object]:
    """The address (an integer) as a ``void*``."""

    def codegen(context: object, builder: object, signature: object, args: list[object]) -> object:
        return builder.inttoptr(args[0], cgutils.voidptr_t)

    return types.voidptr(types.intp), codegen


_mj_step = types.ExternalFunction("mj_step", types.void(types.voidptr, types.voidptr))

_jit = numba.njit(cache=False, fastmath=False, error_model="numpy")


@_jit
def mj_step(model: int, data: int) -> None:
    """``mj_step(m, d)`` on the model and data at these addresses (call :func:`load_libmujoco`
    before compiling a kernel that calls this)."""
    _mj_step(_pointer(model), _pointer(data))


@_jit
def contact_count(data: int, layout: np.ndarray) -> int:
    """``mjData.ncon`` of the data at ``data`` (``layout``: :meth:`DataLayout.as_array`)."""
    return numba.carray(_pointer(data + layout[0]), 1, np.int32)[0]


@_jit
def constraint_count(data: int, layout: np.ndarray) -> int:
    """``mjData.nefc``."""
    return numba.carray(_pointer(data + layout[1]), 1, np.int32)[0]


@_jit
def contact_fields(data: int, layout: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Views of the geom pairs (ncon, 2) and the ``efc_address`` (ncon,) of the current
    contacts (valid until the next step)."""
    ncon = contact_count(data, layout)
    records = numba.carray(_pointer(data + layout[2]), 1, np.intp)[0]
    words = layout[4] // 4
    fields = numba.carray(_pointer(records), (ncon, words), np.int32)
    geom = layout[5] // 4
    return fields[:, geom : geom + 2], fields[:, layout[6] // 4]


@_jit
def constraint_forces(data: int, layout: np.ndarray) -> np.ndarray:
    """A view of ``mjData.efc_force`` (nefc,) (valid until the next step)."""
    nefc = constraint_count(data, layout)
    forces = numba.carray(_pointer(data + layout[3]), 1, np.intp)[0]
    return numba.carray(_pointer(forces), nefc, np.float64)
