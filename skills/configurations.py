"""Named joint configurations of one robot, kept in a YAML file.

File format (version 1)::

    version: 1
    kind: configurations
    robot: iiwa14
    joint_names: [joint1, joint2, joint3, joint4, joint5, joint6, joint7]
    configurations:
      home:
        joints: [0.0, 0.5, 0.0, -1.2, 0.0, 0.8, 0.0]   # rad, in joint_names order
        stored_at: '2025-01-31T12:00:00Z'               # ISO-8601, UTC

Storing a name that exists overwrites it, as in the published system. Every change re-reads the
file, applies the change and writes the file atomically, so a failed write, a rejected value or a
corrupt or foreign file never alters what is on disk. The store knows no robot: its name, joint
names and joint limits are passed in.
"""

from __future__ import annotations

import keyword
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
import yaml
from pydantic import BeforeValidator

from skills.errors import FileFormatError, SkillsError
from skills.fileio import atomic_write_text
from skills.schema import StrictModel, validate
from skills.schema_types import Accepts

FILE_KIND = "configurations"
FILE_VERSION = 1


class ConfigurationError(SkillsError, ValueError):
    """An invalid configuration or store argument."""


class ConfigurationNameError(ConfigurationError):
    """A configuration name that is not usable as a Python identifier."""


class JointCountError(ConfigurationError):
    """A joint vector with the wrong number of values."""


class NonFiniteJointError(ConfigurationError):
    """A joint vector with a NaN or infinite value."""


class JointLimitError(ConfigurationError):
    """A joint vector outside the joint limits."""


class UnknownConfigurationError(ConfigurationError, KeyError):
    """A configuration name that is not in the store; the message lists the known names."""

    def __str__(self) -> str:
        return str(self.args[0])


@dataclass(frozen=True)
class NamedConfiguration:
    """One stored configuration.

    Attributes:
        name: its name, a Python identifier.
        joints: joint positions (rad), in the store's joint order.
        stored_at: when it was stored (UTC).
    """

    name: str
    joints: np.ndarray
    stored_at: datetime


def _format_time(moment: datetime) -> str:
    return moment.astimezone(UTC).isoformat(timespec="seconds").replace("+00:00", "Z")


def _utc_time(stamp: object) -> datetime:
    """``stamp`` (a datetime, or an ISO-8601 text) in UTC; one without a zone is taken as UTC."""
    moment = stamp if isinstance(stamp, datetime) else datetime.fromisoformat(str(stamp))
    if moment.tzinfo is None:
        moment = moment.replace(tzinfo=UTC)
    return moment.astimezone(UTC)


class StoredConfiguration(StrictModel, frozen=True):
    """One entry of the file, as stored: joint positions (rad) and when they were stored."""

    joints: list[float]
    stored_at: Annotated[
        datetime,
        BeforeValidator(_utc_time),
        Accepts("an ISO-8601 time such as '2025-01-31T12:00:00Z'"),
    ]


class ConfigurationsFile(StrictModel, frozen=True):
    """The file's schema; its robot and joint names are checked against the store's."""

    kind: Literal[FILE_KIND]
    version: Literal[FILE_VERSION]
    robot: str
    joint_names: list[str]
    configurations: dict[str, StoredConfiguration] | None


class ConfigurationStore:
    """The named joint configurations of one robot, backed by a YAML file.

    Args:
        path: the YAML file; it is read if it exists and created by the first :meth:`store`.
        robot: the robot's name, compared with the file's ``robot`` field.
        joint_names: the joint names, in the order of every joint vector.
        lower: lower joint limits (rad).
        upper: upper joint limits (rad).

    Raises:
        ConfigurationError: limits or names of different lengths, non-finite limits, lower
            above upper, or repeated joint names.
        FileFormatError: the file exists but is not valid YAML, or is of another kind, version,
            robot or joint set, or holds an invalid entry; the message names the file, the
            field and the expected value.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        robot: str,
        joint_names: Sequence[str],
        lower: np.ndarray,
        upper: np.ndarray,
    ) -> None:
        self.path = Path(path)
        self.robot = str(robot)
        self.joint_names = tuple(str(name) for name in joint_names)
        self._lower = np.array(lower, dtype=float)
        self._upper = np.array(upper, dtype=float)
        dof = len(self.joint_names)
        if self._lower.shape != (dof,) or self._upper.shape != (dof,):
            raise ConfigurationError(
                f"limits have shapes {self._lower.shape} and {self._upper.shape}, "
                f"expected ({dof},) for joints {list(self.joint_names)}"
            )
        if not (np.all(np.isfinite(self._lower)) and np.all(np.isfinite(self._upper))):
            raise ConfigurationError("joint limits must be finite")
        if np.any(self._lower > self._upper):
            raise ConfigurationError("lower joint limits exceed upper ones")
        if len(set(self.joint_names)) != dof:
            raise ConfigurationError(f"joint names repeat: {list(self.joint_names)}")
        self._entries: dict[str, NamedConfiguration] = self._read()

    def names(self) -> list[str]:
        """The stored names, in file order."""
        return list(self._entries)

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def get(self, name: str) -> np.ndarray:
        """The joint positions (rad) stored under ``name``, as a new array.

        Raises:
            UnknownConfigurationError: ``name`` is not stored; the message lists the known names.
        """
        return self.entry(name).joints.copy()

    def entry(self, name: str) -> NamedConfiguration:
        """The configuration stored under ``name``, with its time stamp.

        Raises:
            UnknownConfigurationError: ``name`` is not stored; the message lists the known names.
        """
        if name not in self._entries:
            raise self._unknown(name, self._entries)
        return self._entries[name]

    def store(self, name: str, q: np.ndarray) -> NamedConfiguration:
        """Store ``q`` under ``name``, overwriting a configuration of that name.

        Args:
            name: a Python identifier that is not a keyword.
            q: joint positions (rad), within the joint limits.

        Returns:
            The stored configuration.

        Raises:
            ConfigurationNameError, JointCountError, NonFiniteJointError, JointLimitError: an
                invalid name or value; the file is not touched.
            FileFormatError: the file on disk is corrupt or foreign; it is not touched.
        """
        self._check_name(name)
        joints = self._check_joints(q, f"configuration {name!r}")
        entries = self._read()
        entry = NamedConfiguration(name, joints, datetime.now(UTC).replace(microsecond=0))
        entries[name] = entry
        self._write(entries)
        return entry

    def remove(self, name: str) -> None:
        """Remove the configuration ``name`` from the file.

        Raises:
            UnknownConfigurationError: ``name`` is not stored; the message lists the known names.
            FileFormatError: the file on disk is corrupt or foreign; it is not touched.
        """
        entries = self._read()
        if name not in entries:
            raise self._unknown(name, entries)
        del entries[name]
        self._write(entries)

    def reload(self) -> None:
        """Re-read the file, e.g. after another program changed it.

        Raises:
            FileFormatError: the file is corrupt or foreign; the store keeps its previous content.
        """
        self._entries = self._read()

    def _unknown(
        self, name: str, entries: Mapping[str, NamedConfiguration]
    ) -> UnknownConfigurationError:
        known = ", ".join(entries) or "none"
        return UnknownConfigurationError(
            f"{self.path}: unknown configuration {name!r}; known configurations: {known}"
        )

    def _check_name(self, name: object) -> None:
        if not isinstance(name, str) or not name.isidentifier() or keyword.iskeyword(name):
            raise ConfigurationNameError(
                f"configuration name {name!r} is not usable as a Python identifier"
            )

    def _check_joints(self, q: object, what: str) -> np.ndarray:
        joints = np.array(q, dtype=float)
        dof = len(self.joint_names)
        if joints.shape != (dof,):
            raise JointCountError(f"{what} has shape {joints.shape}, expected ({dof},)")
        if not np.all(np.isfinite(joints)):
            raise NonFiniteJointError(f"{what} has a NaN or infinite value: {joints.tolist()}")
        outside = np.flatnonzero((joints < self._lower) | (joints > self._upper))
        if outside.size:
            details = ", ".join(
                f"{self.joint_names[i]} = {joints[i]:.6g} not in "
                f"[{self._lower[i]:.6g}, {self._upper[i]:.6g}]"
                for i in outside
            )
            raise JointLimitError(f"{what} is outside the joint limits (rad): {details}")
        return joints

    def _read(self) -> dict[str, NamedConfiguration]:
        """Parse and validate the file; an absent file is an empty store."""
        if not self.path.exists():
            return {}
        try:
            document = yaml.safe_load(self.path.read_text(encoding="utf-8"))
        except (yaml.YAMLError, UnicodeDecodeError) as exc:
            raise FileFormatError(f"{self.path}: not a valid YAML file ({exc})") from exc
        stored = validate(ConfigurationsFile, document, self.path, FileFormatError)
        if stored.robot != self.robot:
            raise FileFormatError(
                f"{self.path}: field 'robot' is {stored.robot!r}, expected {self.robot!r}"
            )
        if tuple(stored.joint_names) != self.joint_names:
            raise FileFormatError(
                f"{self.path}: field 'joint_names' is {stored.joint_names!r}, "
                f"expected {list(self.joint_names)}"
            )
        entries = (stored.configurations or {}).items()
        return {name: self._checked_entry(name, entry) for name, entry in entries}

    def _checked_entry(self, name: str, entry: StoredConfiguration) -> NamedConfiguration:
        field = f"configurations.{name}"
        try:
            self._check_name(name)
        except ConfigurationNameError as exc:
            raise FileFormatError(f"{self.path}: field {field!r}: {exc}") from exc
        try:
            joints = self._check_joints(entry.joints, f"field '{field}.joints'")
        except ConfigurationError as exc:
            raise FileFormatError(f"{self.path}: {exc}") from exc
        return NamedConfiguration(name, joints, entry.stored_at)

    def _write(self, entries: dict[str, NamedConfiguration]) -> None:
        document = {
            "version": FILE_VERSION,
            "kind": FILE_KIND,
            "robot": self.robot,
            "joint_names": list(self.joint_names),
            "configurations": {
                name: {
                    "joints": [float(v) for v in entry.joints],
                    "stored_at": _format_time(entry.stored_at),
                }
                for name, entry in entries.items()
            },
        }
        text = yaml.safe_dump(document, sort_keys=False, default_flow_style=None)
        atomic_write_text(self.path, text)
        self._entries = entries


__all__ = [
    "FILE_KIND",
    "FILE_VERSION",
    "ConfigurationError",
    "ConfigurationNameError",
    "ConfigurationStore",
    "JointCountError",
    "JointLimitError",
    "NamedConfiguration",
    "NonFiniteJointError",
    "UnknownConfigurationError",
]
