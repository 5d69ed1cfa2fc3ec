"""Recorded demonstrations: the :class:`Demonstration` data type, a recording buffer, file I/O.

A demonstration is a sampled end-effector trajectory in the world frame: times (s), positions
(m), attitudes as unit quaternions (w-x-y-z), optionally the joint positions (rad) of a 7-axis
arm and a gripper opening. Construction validates everything and fixes quaternion sign
continuity, so that downstream code (DMP fitting, plots) can rely on it.

File format (npz, written atomically): the arrays ``t``, ``position``, ``quaternion`` and, when
present, ``joint_positions`` and ``gripper``, plus the 0-d string array ``header`` holding a JSON
object ``{"kind": "demonstration", "version": 1, "units": {...}, "frame": "world",
"quaternion_order": "wxyz"}`` (its schema: :class:`DemonstrationHeader`).
"""

from __future__ import annotations

import os
from dataclasses import InitVar, dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from skills import spatial as quat
from skills.errors import FileFormatError, SkillsError
from skills.fileio import read_header, read_npz, write_npz
from skills.schema import StrictModel, exactly, validate

FloatArray = NDArray[np.float64]

MIN_SAMPLES = 10
"""Fewest samples a demonstration accepts."""

QUATERNION_TOLERANCE = 1e-6
"""Largest accepted deviation of a quaternion's norm from 1 (without ``normalise``)."""

N_JOINTS = 7
FILE_KIND = "demonstration"
FILE_VERSION = 1
UNITS = {"t": "s", "position": "m", "joint_positions": "rad"}
FRAME = "world"
QUATERNION_ORDER = "wxyz"


class DemonstrationHeader(StrictModel, frozen=True):
    """The schema of a file's header: its kind and version, and the units, frame and quaternion
    order of its arrays, which are this module's."""

    kind: Literal[FILE_KIND]
    version: Literal[FILE_VERSION]
    units: exactly(UNITS)
    frame: Literal[FRAME]
    quaternion_order: Literal[QUATERNION_ORDER]


class DemonstrationError(SkillsError, ValueError):
    """Invalid demonstration data: the message names the field, the fault and what is accepted."""


def _array(name: str, value: ArrayLike, shape: tuple[int, ...], unit: str) -> FloatArray:
    """A read-only float64 copy of ``value`` after checking shape and finiteness."""
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise DemonstrationError(f"{name} must be numeric ({unit})") from exc
    if array.shape != shape:
        expected = "(" + ", ".join(str(n) for n in shape) + ("," if len(shape) == 1 else "") + ")"
        raise DemonstrationError(f"{name} must have shape {expected} ({unit}), got {array.shape}")
    if not np.all(np.isfinite(array)):
        index = tuple(int(i) for i in np.argwhere(~np.isfinite(array))[0])
        raise DemonstrationError(f"{name} must be finite ({unit}); entry {index} is {array[index]}")
    array.setflags(write=False)
    return array


@dataclass(frozen=True, eq=False)
class Demonstration:
    """One demonstrated end-effector trajectory, validated on construction.

    Args:
        t: sample times (N,), s, strictly increasing, N >= :data:`MIN_SAMPLES`.
        position: positions (N, 3), m, world frame.
        quaternion: attitudes (N, 4), unit quaternions w-x-y-z, world frame. Signs are made
            continuous (consecutive dot products >= 0) on construction.
        joint_positions: optional joint positions (N, 7), rad.
        gripper: optional gripper opening (N,) (the gripper's own unit).
        normalise: scale quaternions to unit norm instead of rejecting norms off by more than
            :data:`QUATERNION_TOLERANCE`.

    Raises:
        DemonstrationError: naming what was wrong and what is accepted.
    """

    t: FloatArray
    position: FloatArray
    quaternion: FloatArray
    joint_positions: FloatArray | None = None
    gripper: FloatArray | None = None
    normalise: InitVar[bool] = False

    def __post_init__(self, normalise: bool) -> None:
        if np.ndim(self.t) != 1:
            raise DemonstrationError(f"t must be 1-D (N,), s; got {np.ndim(self.t)} dimensions")
        n = len(self.t)
        if n < MIN_SAMPLES:
            raise DemonstrationError(
                f"a demonstration needs at least {MIN_SAMPLES} samples, got {n}"
            )
        t = _array("t", self.t, (n,), "s")
        steps = np.diff(t)
        if np.any(steps <= 0.0):
            k = int(np.argmax(steps <= 0.0))
            raise DemonstrationError(
                f"t must increase strictly (s); t[{k + 1}] = {float(t[k + 1])!r} does not exceed "
                f"t[{k}] = {float(t[k])!r}"
            )
        position = _array("position", self.position, (n, 3), "m, world frame")
        quaternion = _array("quaternion", self.quaternion, (n, 4), "w, x, y, z")
        norm = np.linalg.norm(quaternion, axis=1)
        if normalise:
            if np.any(norm < 0.5):
                k = int(np.argmin(norm))
                raise DemonstrationError(
                    f"quaternion[{k}] has norm {norm[k]:.6g}; normalise accepts norms >= 0.5"
                )
            quaternion = quat.normalise(quaternion)
        elif np.any(np.abs(norm - 1.0) > QUATERNION_TOLERANCE):
            k = int(np.argmax(np.abs(norm - 1.0)))
            raise DemonstrationError(
                f"quaternion[{k}] has norm {norm[k]:.9g}; unit quaternions (w, x, y, z) within "
                f"{QUATERNION_TOLERANCE:g} are accepted (or pass normalise=True)"
            )
        quaternion = quat.make_continuous(quaternion)
        quaternion.setflags(write=False)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "position", position)
        object.__setattr__(self, "quaternion", quaternion)
        if self.joint_positions is not None:
            joints = _array("joint_positions", self.joint_positions, (n, N_JOINTS), "rad")
            object.__setattr__(self, "joint_positions", joints)
        if self.gripper is not None:
            object.__setattr__(self, "gripper", _array("gripper", self.gripper, (n,), "opening"))

    def __len__(self) -> int:
        return len(self.t)

    @property
    def duration(self) -> float:
        """Time from the first to the last sample (s)."""
        return float(self.t[-1] - self.t[0])

    @property
    def path_length(self) -> float:
        """Length of the position path (m), the sum of the distances between samples."""
        return float(np.linalg.norm(np.diff(self.position, axis=0), axis=1).sum())

    def header(self) -> dict[str, Any]:
        """The JSON header stored in the npz file."""
        return {
            "kind": FILE_KIND,
            "version": FILE_VERSION,
            "units": dict(UNITS),
            "frame": FRAME,
            "quaternion_order": QUATERNION_ORDER,
        }

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the demonstration atomically as npz with its JSON header."""
        arrays: dict[str, NDArray[Any]] = {
            "t": self.t,
            "position": self.position,
            "quaternion": self.quaternion,
        }
        if self.joint_positions is not None:
            arrays["joint_positions"] = self.joint_positions
        if self.gripper is not None:
            arrays["gripper"] = self.gripper
        write_npz(path, self.header(), arrays)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Demonstration:
        """Read a file written by :meth:`save`, validating header and data.

        Raises:
            FileFormatError: for a corrupt or foreign file or invalid data, naming the file,
                the field and the expected value.
        """
        arrays = read_npz(path, FILE_KIND)
        validate(DemonstrationHeader, read_header(arrays, path), path, FileFormatError)
        for name in ("t", "position", "quaternion"):
            if name not in arrays:
                raise FileFormatError(f"{path}: missing array {name!r}")
        try:
            return cls(
                arrays["t"],
                arrays["position"],
                arrays["quaternion"],
                joint_positions=arrays.get("joint_positions"),
                gripper=arrays.get("gripper"),
            )
        except DemonstrationError as exc:
            raise FileFormatError(f"{path}: {exc}") from exc


class RecordingBuffer:
    """Collects samples during a recording (e.g. kinesthetic teaching at 100 Hz or more).

    Storage is preallocated and doubles when full, so :meth:`append` costs amortised O(1) and
    never reallocates per sample.

    Args:
        record_joint_positions: whether every sample carries joint positions (7,), rad.
        record_gripper: whether every sample carries a gripper opening.
        capacity: initial number of samples to allocate (>= 1).
    """

    def __init__(
        self,
        *,
        record_joint_positions: bool = False,
        record_gripper: bool = False,
        capacity: int = 1024,
    ) -> None:
        if isinstance(capacity, bool) or not isinstance(capacity, int) or capacity < 1:
            raise DemonstrationError(f"capacity must be an integer >= 1, got {capacity!r}")
        self._record_joints = record_joint_positions
        self._record_gripper = record_gripper
        self._size = 0
        self._t = np.empty(capacity)
        self._position = np.empty((capacity, 3))
        self._quaternion = np.empty((capacity, 4))
        self._joints = np.empty((capacity, N_JOINTS)) if record_joint_positions else None
        self._gripper = np.empty(capacity) if record_gripper else None

    def __len__(self) -> int:
        return self._size

    @property
    def capacity(self) -> int:
        """Samples that fit before the storage grows."""
        return len(self._t)

    def append(
        self,
        t: float,
        position: ArrayLike,
        quaternion: ArrayLike,
        joint_positions: ArrayLike | None = None,
        gripper: float | None = None,
    ) -> None:
        """Add one sample.

        Args:
            t: time (s), greater than the previous sample's.
            position: position (3,), m, world frame.
            quaternion: attitude (4,), w-x-y-z, world frame.
            joint_positions: joint positions (7,), rad; required iff recorded.
            gripper: gripper opening; required iff recorded.

        Raises:
            DemonstrationError: for a wrong shape, a missing or unexpected optional field, or a
                time that does not increase.
        """
        if (joint_positions is None) == self._record_joints:
            state = "requires" if self._record_joints else "was created without"
            raise DemonstrationError(f"this buffer {state} joint_positions (7,), rad")
        if (gripper is None) == self._record_gripper:
            state = "requires" if self._record_gripper else "was created without"
            raise DemonstrationError(f"this buffer {state} gripper")
        time = float(t)
        if self._size and not time > self._t[self._size - 1]:
            raise DemonstrationError(
                f"t must increase strictly (s); {time!r} follows {float(self._t[self._size - 1])!r}"
            )
        if self._size == self.capacity:
            self._grow()
        k = self._size
        self._position[k] = _array("position", position, (3,), "m, world frame")
        self._quaternion[k] = _array("quaternion", quaternion, (4,), "w, x, y, z")
        if self._joints is not None:
            self._joints[k] = _array("joint_positions", joint_positions, (N_JOINTS,), "rad")
        if self._gripper is not None and gripper is not None:
            self._gripper[k] = float(gripper)
        self._t[k] = time
        self._size += 1

    def _grow(self) -> None:
        capacity = 2 * self.capacity

        def grown(array: FloatArray) -> FloatArray:
            bigger = np.empty((capacity, *array.shape[1:]))
            bigger[: self._size] = array[: self._size]
            return bigger

        self._t = grown(self._t)
        self._position = grown(self._position)
        self._quaternion = grown(self._quaternion)
        if self._joints is not None:
            self._joints = grown(self._joints)
        if self._gripper is not None:
            self._gripper = grown(self._gripper)

    def clear(self) -> None:
        """Forget all samples (the storage is kept)."""
        self._size = 0

    def to_demonstration(self, *, normalise: bool = False) -> Demonstration:
        """The samples so far as a validated :class:`Demonstration` (copies)."""
        n = self._size
        return Demonstration(
            self._t[:n],
            self._position[:n],
            self._quaternion[:n],
            joint_positions=None if self._joints is None else self._joints[:n],
            gripper=None if self._gripper is None else self._gripper[:n],
            normalise=normalise,
        )
