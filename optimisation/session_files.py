"""The folder format of a learning session: its description and one record file per update.

::

    <folder>/session.json              what the session is: updater, hyperparameters, seed, ...
    <folder>/update_0000/record.npz    the initial distribution, updater state, RNG states, and
                                       the cost of the initial mean
    <folder>/update_0001/record.npz    update 1: samples, seeds, cost components, metrics, the
                                       updater's sample weights, the new distribution and state,
                                       the cost of the new mean, the RNG states after it
    ...

Each record is written into a hidden temporary folder that is then renamed (atomic on POSIX), so a
run killed at any moment leaves only complete updates. ``record.npz`` carries a JSON header with
``kind``, ``version`` and the names of its arrays (:class:`RecordHeader`), validated on load;
``session.json`` (:class:`SessionFile`) carries them too and must match the session that opens
the folder.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import torch
from pydantic import Field

from optimisation.costs import CostBreakdown
from optimisation.distributions import GaussianDistribution
from optimisation.errors import SessionError
from optimisation.records import UpdateRecord
from optimisation.updaters.base import Updater
from skills.errors import FileFormatError
from skills.fileio import atomic_write_text, read_header, read_npz, write_npz
from skills.schema import StrictModel, validate
from skills.schema_types import Accepts

SESSION_FILE = "session.json"
RECORD_FILE = "record.npz"
SESSION_KIND = "optimisation_session"
RECORD_KIND = "optimisation_update"
FILE_VERSION = 1

NumpyRngState = Annotated[dict[str, Any], Accepts("a numpy bit-generator state (a mapping)")]
"""``numpy.random.Generator.bit_generator.state``, as JSON data."""


class SessionFile(StrictModel, frozen=True):
    """The schema of ``session.json`` (what :func:`session_identity` writes)."""

    kind: Literal[SESSION_KIND]
    version: Literal[FILE_VERSION]
    updater: str
    parameters: dict[str, Any]
    samples_per_update: int = Field(ge=1)
    seed: int = Field(ge=0)
    size: int = Field(ge=1)
    initial: list[float]
    initial_covariance: float | list[list[float]]
    description: dict[str, Any]


class RecordHeader(StrictModel, frozen=True):
    """The schema of a record's header: its update index, the names of its state, cost and
    metric arrays (``state_<name>``, ``cost_<name>``, ...) and the numpy RNG state after it."""

    kind: Literal[RECORD_KIND]
    version: Literal[FILE_VERSION]
    index: int = Field(ge=0)
    state: list[str]
    costs: list[str]
    metrics: list[str]
    mean_costs: list[str]
    mean_metrics: list[str]
    numpy_rng: NumpyRngState


def session_identity(
    updater: Updater,
    samples_per_update: int,
    seed: int,
    distribution: GaussianDistribution,
    description: Mapping[str, Any] | None,
) -> dict[str, Any]:
    """The content of ``session.json`` (plain JSON data) for a session of these settings."""
    return json.loads(
        json.dumps(
            {
                "kind": SESSION_KIND,
                "version": FILE_VERSION,
                "updater": updater.name,
                "parameters": updater.parameters(),
                "samples_per_update": samples_per_update,
                "seed": seed,
                "size": distribution.size,
                "initial": distribution.to_arrays()["mean"].tolist(),
                "initial_covariance": distribution.to_arrays()["covariance"].tolist(),
                "description": dict(description or {}),
            }
        )
    )


def check_session_file(folder: Path, identity: Mapping[str, Any]) -> None:
    """Write ``folder/session.json`` if it is missing, else check that it holds ``identity``.

    Raises:
        FileFormatError: an unreadable ``session.json``, or one that is no session description
            (another kind or version, a missing, unknown or malformed field).
        SessionError: a ``session.json`` of another session, naming the fields that differ.
    """
    path = folder / SESSION_FILE
    if not path.exists():
        atomic_write_text(path, json.dumps(identity, indent=1) + "\n")
        return
    try:
        stored = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise FileFormatError(f"{path}: unreadable session description ({exc})") from exc
    validate(SessionFile, stored, path, FileFormatError)
    if stored != identity:
        differing = sorted(
            key for key in set(stored) | set(identity) if stored.get(key) != identity.get(key)
        )
        raise SessionError(
            f"{folder} holds another session (fields {', '.join(differing)} differ); "
            "use a new output folder or the same configuration"
        )


def remove_partial_records(folder: Path) -> None:
    """Delete the temporary folders of records whose writing was interrupted."""
    for stale in folder.glob(".update_*.partial"):
        shutil.rmtree(stale, ignore_errors=True)


def _folder_name(index: int) -> str:
    return f"update_{index:04d}"


def save_record(folder: Path, record: UpdateRecord) -> Path:
    """Write ``record`` to ``folder/update_<index>/record.npz`` atomically (a renamed folder)."""
    target = folder / _folder_name(record.index)
    staging = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".partial", dir=folder))
    try:
        arrays: dict[str, np.ndarray] = {
            **{f"distribution_{k}": v for k, v in record.distribution.to_arrays().items()},
            **{f"state_{k}": v.numpy() for k, v in record.state.items()},
            "samples": record.samples.numpy(),
            "seeds": record.seeds,
            "weights": record.weights.numpy(),
            **{f"cost_{k}": v.numpy() for k, v in record.costs.components.items()},
            **{f"metric_{k}": v.numpy() for k, v in record.metrics.items()},
            **{f"mean_cost_{k}": v.numpy() for k, v in record.mean_costs.components.items()},
            **{f"mean_metric_{k}": v.numpy() for k, v in record.mean_metrics.items()},
            "torch_rng": record.torch_rng.numpy(),
        }
        header = {
            "kind": RECORD_KIND,
            "version": FILE_VERSION,
            "index": record.index,
            "state": list(record.state),
            "costs": list(record.costs.components),
            "metrics": list(record.metrics),
            "mean_costs": list(record.mean_costs.components),
            "mean_metrics": list(record.mean_metrics),
            "numpy_rng": record.numpy_rng,
        }
        write_npz(staging / RECORD_FILE, header, arrays)
        os.replace(staging, target)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    return target


def load_record(path: Path) -> UpdateRecord:
    """Read a ``record.npz`` written by :func:`save_record`.

    Raises:
        FileFormatError: a corrupt or foreign file, naming the file and the field.
    """
    arrays = read_npz(path, RECORD_KIND)
    header = validate(RecordHeader, read_header(arrays, path), path, FileFormatError)

    def array(name: str) -> np.ndarray:
        if name not in arrays:
            raise FileFormatError(f"{path}: missing array {name!r}")
        return arrays[name]

    def tensors(prefix: str, names: list[str]) -> dict[str, torch.Tensor]:
        return {name: torch.from_numpy(array(f"{prefix}_{name}")) for name in names}

    try:
        distribution = GaussianDistribution.from_arrays(
            {k: array(f"distribution_{k}") for k in ("mean", "covariance")}
        )
    except (ValueError, TypeError) as exc:
        raise FileFormatError(f"{path}: invalid distribution ({exc})") from exc
    return UpdateRecord(
        index=header.index,
        distribution=distribution,
        state=tensors("state", header.state),
        samples=torch.from_numpy(array("samples")),
        seeds=array("seeds"),
        costs=CostBreakdown(tensors("cost", header.costs)),
        metrics=tensors("metric", header.metrics),
        weights=torch.from_numpy(array("weights")),
        mean_costs=CostBreakdown(tensors("mean_cost", header.mean_costs)),
        mean_metrics=tensors("mean_metric", header.mean_metrics),
        torch_rng=torch.from_numpy(array("torch_rng")),
        numpy_rng=header.numpy_rng,
    )


def load_records(folder: str | os.PathLike[str]) -> list[UpdateRecord]:
    """The complete records 0, 1, ... of a session folder, in order (stops at the first gap)."""
    root = Path(folder)
    records = []
    while (root / _folder_name(len(records)) / RECORD_FILE).is_file():
        records.append(load_record(root / _folder_name(len(records)) / RECORD_FILE))
    return records
