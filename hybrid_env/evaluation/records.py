"""One episode of the strategy comparison as its journal stores it, and the key of an episode.

:class:`EpisodeRecord` is the typed record; its JSON form (:meth:`EpisodeRecord.to_json`) is the
line the journal of ``benchmarks.compare_strategies`` holds per episode and the entry of the
``episodes`` list of its JSON output. Records of earlier runs, written before the journal held
``blocks``, ``perception_bias``, ``checkpoint``, ``robot_model``, ``perception_noise``,
``site_yaw`` and ``patch_seeds`` (or where an episode ran:
``node``, ``wait_s``, ``overhead_s``; or its audit against the safety limits:
``peak_speed_ratio``, ``environment_over_limit``), read with those fields' defaults (NaN for
the audit: not measured); records with the one
``peak_contact_force`` of all robot contacts (before the contact categories) are refused with a
message saying so: their figure cannot be split into the categories.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import MISSING, dataclass, fields
from typing import Any

from hybrid_env.errors import HybridEnvError
from hybrid_env.scene.contacts import PEAK_FORCE_KEYS

KEY_FIELDS: tuple[str, ...] = (
    "strategy",
    "robot",
    "robot_model",
    "perception",
    "condition",
    "seed",
)
"""The fields that identify an episode."""
Key = tuple[str, str, str, str, str, int]
"""(strategy, robot, robot_model, perception, condition, seed)."""
IDEAL_ROBOT = "ideal"
"""The robot model of records written before the journal held one."""
NO_BIAS: tuple[float, float, float] = (0.0, 0.0, 0.0)
"""A perception bias (m, world) of none."""
DETERMINISTIC_FIELDS: tuple[str, ...] = (
    "success",
    "position_error",
    "orientation_error",
    "duration",
    "path_length",
    "mean_squared_jerk",
    *PEAK_FORCE_KEYS,
    "peak_speed_ratio",
    "environment_over_limit",
    "decisions",
)
"""The episode fields that do not depend on the machine, its load or the execution backend:
two runs of the same seeded episode agree on them."""
OPTIONAL_FIELDS: tuple[str, ...] = ("error", "trajectory", "node", "wait_s", "overhead_s")
"""The fields :meth:`EpisodeRecord.to_json` leaves out when they are None."""
SUMMED_FORCE_FIELD = "peak_contact_force"
"""The field of records written before the contact categories: one peak over all robot
contacts (self-collision and gripper–table included)."""


class EpisodeRecordError(HybridEnvError, ValueError):
    """An episode record with a missing or unknown field."""


def episode_key(record: Mapping[str, Any]) -> Key:
    """The key that identifies an episode: (strategy, robot, robot_model, perception,
    condition, seed).

    Args:
        record: a mapping with the :data:`KEY_FIELDS` (a record's JSON form, a task); one
            without ``robot_model`` is of the ideal robot.
    """
    return (
        str(record["strategy"]),
        str(record["robot"]),
        str(record.get("robot_model", IDEAL_ROBOT)),
        str(record["perception"]),
        str(record["condition"]),
        int(record["seed"]),
    )


@dataclass(frozen=True)
class EpisodeRecord:
    """One episode of one strategy in one cell of the comparison grid.

    Attributes:
        strategy, robot, perception, condition, seed, robot_model: the episode's key
            (:data:`KEY_FIELDS`; ``robot_model`` is ``"ideal"`` or ``"realistic"``).
        success: every block ended in its slot.
        position_error: final block position error (m), the worst block's; NaN if it raised.
        orientation_error: final block orientation error (rad), the worst block's.
        duration: simulated time of the episode (s).
        compute_time: wall-clock time of the episode (s).
        peak_force_environment: largest robot–environment contact normal force (N): table,
            pedestal, floor, assembly-site cells.
        peak_force_block: largest robot–block contact normal force (N), grasping included.
        peak_force_person: largest robot–person contact normal force (N): the obstacle standing
            for a body region (:mod:`hybrid_env.scene.person`); 0 without one.
        peak_force_self: largest robot–robot (self-collision) contact normal force (N).
        peak_speed_ratio: the largest |q̇| / datasheet speed limit over the arm joints and
            physics steps (1: at the limit); NaN in records written before it was measured.
        environment_over_limit: the longest stretch (s) of physics steps whose
            robot–environment force exceeded 150 N (the audit allows an impact transient of
            10 ms); NaN in records written before it was measured.
        path_length: length of the TCP path (m).
        mean_squared_jerk: mean squared jerk of the TCP path (m²/s⁶).
        decisions: behaviour-tree leaf results (or policy decisions).
        tree_status, tree_reason, ticks: how the tree run ended (``"error"`` if it raised).
        blocks_placed: blocks in their slots at the end.
        blocks: blocks in the patch.
        perception_bias: (3,) m, world, added to every position-only perception.
        checkpoint: the policy of ``learned_options``, else None.
        perception_noise: standard deviation (m) of position-only perception's Gaussian
            error, one draw per object and episode.
        site_yaw: the assembly site's yaw about the vertical in this run's episodes (rad).
        patch_seeds: whether the episode's Voronoi patch is seeded by its seed (else patch 0).
        error: ``"<class>: <message>"`` of the exception the episode raised, else None.
        trajectory: the TCP path (``positions``: [x, y, z] in m, world, every 10 ms;
            ``kinds``: the option kind per point; ``quaternions``: w-x-y-z), when kept.
        node: where it ran (:attr:`hybrid_env.execution.Outcome.node`: a host name, or
            ``"IP/node id"`` on Ray), when known.
        wait_s: from its submission to its start (s), when known.
        overhead_s: the execution backend's own time for it (s; hand-over to a worker and
            return of the result, the queue wait not counted), when known.
    """

    strategy: str
    robot: str
    perception: str
    condition: str
    seed: int
    success: bool
    position_error: float
    orientation_error: float
    duration: float
    compute_time: float
    peak_force_environment: float
    peak_force_block: float
    peak_force_person: float
    peak_force_self: float
    path_length: float
    mean_squared_jerk: float
    decisions: int
    tree_status: str
    tree_reason: str
    ticks: int
    blocks_placed: int
    blocks: int = 1
    perception_bias: tuple[float, float, float] = NO_BIAS
    checkpoint: str | None = None
    robot_model: str = IDEAL_ROBOT
    perception_noise: float = 0.0
    site_yaw: float = 0.0
    patch_seeds: bool = False
    peak_speed_ratio: float = math.nan
    environment_over_limit: float = math.nan
    error: str | None = None
    trajectory: dict[str, Any] | None = None
    node: str | None = None
    wait_s: float | None = None
    overhead_s: float | None = None

    @property
    def key(self) -> Key:
        """The episode's key (see :func:`episode_key`)."""
        return episode_key(self.__dict__)

    def to_json(self) -> dict[str, Any]:
        """The record as plain JSON data, the fields in their declared order (those of
        :data:`OPTIONAL_FIELDS` only when set; ``perception_bias`` as a list)."""
        data = {field.name: getattr(self, field.name) for field in fields(self)}
        data["perception_bias"] = list(self.perception_bias)
        for name in OPTIONAL_FIELDS:
            if data[name] is None:
                del data[name]
        return data

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> EpisodeRecord:
        """The record of its JSON form (:meth:`to_json`; fields with a default may be missing).

        Raises:
            EpisodeRecordError: a field missing or not a field of the record.
        """
        if SUMMED_FORCE_FIELD in data:
            raise EpisodeRecordError(
                f"episode record has {SUMMED_FORCE_FIELD!r}, the one peak force of all robot "
                f"contacts of journals written before the contact categories; it cannot be split "
                f"into {', '.join(PEAK_FORCE_KEYS)}: run the episodes again (a new journal)"
            )
        declared = fields(cls)
        names = {field.name for field in declared}
        unknown = sorted(set(data) - names)
        if unknown:
            raise EpisodeRecordError(f"unknown episode record fields {unknown}")
        missing = [f.name for f in declared if f.default is MISSING and f.name not in data]
        if missing:
            raise EpisodeRecordError(f"episode record lacks the fields {missing}")
        values = dict(data)
        if "perception_bias" in values:
            values["perception_bias"] = tuple(values["perception_bias"])
        return cls(**values)
