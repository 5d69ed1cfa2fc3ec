"""Learning sessions: the update loop, in memory or resumable from a folder.

One update draws ``B`` samples from the current distribution (:meth:`Updater.propose`, from a
``torch.Generator``), draws one episode seed per sample (from a ``numpy.random.Generator``; the
physical mode seeds its episodes with them), scores them (:class:`Evaluator`), updates the
distribution and finally scores the new mean, which gives the learning curve. A differentiable
updater (:class:`optimisation.gradient.Adam`) gets the gradient of the summed total cost with
respect to its samples.

:func:`optimise` runs the loop in memory (the benchmarks). :class:`LearningSession` runs it in a
folder, one sub-folder per update::

    <folder>/session.json              what the session is: updater, hyperparameters, seed, ...
    <folder>/update_0000/record.npz    the initial distribution, updater state, RNG states, and
                                       the cost of the initial mean
    <folder>/update_0001/record.npz    update 1: samples, seeds, cost components, metrics, the
                                       updater's sample weights, the new distribution and state,
                                       the cost of the new mean, the RNG states after it
    ...

Each record is written into a hidden temporary folder that is then renamed (atomic on POSIX), so a
run killed at any moment leaves only complete updates; reopening the folder reloads them and
continues from the last one with the stored torch and numpy RNG states, which reproduces an
uninterrupted run bit for bit (evaluation being deterministic). ``record.npz`` carries a JSON
header with ``kind`` and ``version``, validated on load.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from optimisation.costs import CostBreakdown
from optimisation.distributions import DTYPE, GaussianDistribution
from optimisation.errors import SessionError, WeightShapeError, check_count
from optimisation.evaluation import Evaluation, Evaluator
from optimisation.updaters.base import State, Updater
from skills.errors import FileFormatError
from skills.fileio import (
    atomic_write_text,
    check_version,
    read_header,
    read_npz,
    require_field,
    write_npz,
)

SESSION_FILE = "session.json"
RECORD_FILE = "record.npz"
SESSION_KIND = "optimisation_session"
RECORD_KIND = "optimisation_update"
FILE_VERSION = 1
SEED_BOUND = 2**31 - 1
"""Episode seeds are drawn from [0, SEED_BOUND)."""


@dataclass(frozen=True)
class UpdateRecord:
    """Everything about one update (index 0: the initial distribution, no samples).

    Attributes:
        index: 0 for the initial state, k for the k-th update.
        distribution: the distribution after this update.
        state: the updater's state after this update.
        samples: (B, P) the weight vectors evaluated in this update ((0, P) for index 0).
        seeds: (B,) their episode seeds.
        costs: their weighted cost components.
        metrics: their further per-rollout figures.
        weights: (B,) the weight each sample got in the new mean.
        mean_costs: cost components (1,) of the new distribution's mean.
        mean_metrics: further figures (1,) of the new mean.
        torch_rng: the torch generator's state after this update.
        numpy_rng: the numpy generator's ``bit_generator.state`` after this update.
    """

    index: int
    distribution: GaussianDistribution
    state: State
    samples: torch.Tensor
    seeds: np.ndarray
    costs: CostBreakdown
    metrics: Mapping[str, torch.Tensor]
    weights: torch.Tensor
    mean_costs: CostBreakdown
    mean_metrics: Mapping[str, torch.Tensor]
    torch_rng: torch.Tensor = field(repr=False)
    numpy_rng: dict[str, Any] = field(repr=False)

    @property
    def mean_cost(self) -> float:
        """Total cost of the new mean."""
        return float(self.mean_costs.total[0])


def _evaluate(
    evaluator: Evaluator, samples: torch.Tensor, seeds: np.ndarray, gradient: bool
) -> tuple[Evaluation, torch.Tensor | None]:
    if not gradient:
        with torch.no_grad():
            return evaluator(samples, seeds.tolist()), None
    leaf = samples.detach().clone().requires_grad_(True)
    evaluation = evaluator(leaf, seeds.tolist())
    (grad,) = torch.autograd.grad(evaluation.costs.total.sum(), leaf)
    return evaluation, grad


def _detached(evaluation: Evaluation) -> tuple[CostBreakdown, dict[str, torch.Tensor]]:
    metrics = {name: value.detach() for name, value in evaluation.metrics.items()}
    return evaluation.costs.detached(), metrics


def _score_mean(
    evaluator: Evaluator, distribution: GaussianDistribution, rng: np.random.Generator
) -> tuple[CostBreakdown, dict[str, torch.Tensor]]:
    seeds = rng.integers(0, SEED_BOUND, size=1)
    evaluation, _ = _evaluate(evaluator, distribution.mean[None], seeds, gradient=False)
    return _detached(evaluation)


def initial_record(
    distribution: GaussianDistribution,
    updater: Updater,
    evaluator: Evaluator,
    generator: torch.Generator,
    rng: np.random.Generator,
) -> UpdateRecord:
    """Record 0: the initial distribution and state, and the cost of its mean.

    Raises:
        WeightShapeError: the distribution's size differs from the evaluator's.
    """
    if distribution.size != evaluator.size:
        raise WeightShapeError(
            f"the distribution has {distribution.size} weights, the evaluator expects "
            f"{evaluator.size}"
        )
    mean_costs, mean_metrics = _score_mean(evaluator, distribution, rng)
    empty = torch.zeros(0, dtype=DTYPE)
    return UpdateRecord(
        index=0,
        distribution=distribution,
        state=updater.initial_state(distribution),
        samples=torch.zeros(0, distribution.size, dtype=DTYPE),
        seeds=np.zeros(0, dtype=np.int64),
        costs=CostBreakdown({name: empty for name in mean_costs.components}),
        metrics={name: empty for name in mean_metrics},
        weights=empty,
        mean_costs=mean_costs,
        mean_metrics=mean_metrics,
        torch_rng=generator.get_state(),
        numpy_rng=rng.bit_generator.state,
    )


def next_record(
    previous: UpdateRecord,
    updater: Updater,
    evaluator: Evaluator,
    samples_per_update: int,
    generator: torch.Generator,
    rng: np.random.Generator,
) -> UpdateRecord:
    """One update after ``previous`` (see the module docstring)."""
    distribution = previous.distribution
    samples = updater.propose(distribution, previous.state, samples_per_update, generator)
    seeds = rng.integers(0, SEED_BOUND, size=samples.shape[0])
    evaluation, grad = _evaluate(evaluator, samples, seeds, updater.differentiable)
    costs, metrics = _detached(evaluation)
    result = updater.update(distribution, previous.state, samples.detach(), costs.total, grad)
    mean_costs, mean_metrics = _score_mean(evaluator, result.distribution, rng)
    return UpdateRecord(
        index=previous.index + 1,
        distribution=result.distribution,
        state=result.state,
        samples=samples.detach(),
        seeds=seeds.astype(np.int64),
        costs=costs,
        metrics=metrics,
        weights=result.weights,
        mean_costs=mean_costs,
        mean_metrics=mean_metrics,
        torch_rng=generator.get_state(),
        numpy_rng=rng.bit_generator.state,
    )


def generators(seed: int) -> tuple[torch.Generator, np.random.Generator]:
    """The session's torch and numpy generators for ``seed`` (an integer >= 0)."""
    check_count("seed", seed, SessionError, minimum=0)
    return torch.Generator().manual_seed(seed), np.random.default_rng(seed)


def optimise(
    distribution: GaussianDistribution,
    updater: Updater,
    evaluator: Evaluator,
    samples_per_update: int,
    updates: int,
    seed: int,
    on_update: Callable[[UpdateRecord], None] | None = None,
) -> list[UpdateRecord]:
    """Run ``updates`` updates in memory.

    Returns:
        The records 0 (initial) to ``updates``.
    """
    check_count("updates", updates, SessionError, minimum=0)
    generator, rng = generators(seed)
    records = [initial_record(distribution, updater, evaluator, generator, rng)]
    for _ in range(updates):
        records.append(
            next_record(records[-1], updater, evaluator, samples_per_update, generator, rng)
        )
        if on_update is not None:
            on_update(records[-1])
    return records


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
    header = read_header(arrays, path)
    check_version(header, path, FILE_VERSION, RECORD_KIND)

    def array(name: str) -> np.ndarray:
        if name not in arrays:
            raise FileFormatError(f"{path}: missing array {name!r}")
        return arrays[name]

    def tensors(prefix: str, field_name: str) -> dict[str, torch.Tensor]:
        names = header.get(field_name)
        if not isinstance(names, list):
            raise FileFormatError(f"{path}: field {field_name!r} is missing (expected a list)")
        return {name: torch.from_numpy(array(f"{prefix}_{name}")) for name in names}

    try:
        distribution = GaussianDistribution.from_arrays(
            {k: array(f"distribution_{k}") for k in ("mean", "covariance")}
        )
    except (ValueError, TypeError) as exc:
        raise FileFormatError(f"{path}: invalid distribution ({exc})") from exc
    index = require_field(header, "index", path, "an integer >= 0")
    numpy_rng = require_field(header, "numpy_rng", path, "a numpy bit-generator state")
    if not isinstance(index, int) or index < 0 or not isinstance(numpy_rng, dict):
        raise FileFormatError(f"{path}: fields 'index' and 'numpy_rng' are malformed")
    return UpdateRecord(
        index=index,
        distribution=distribution,
        state=tensors("state", "state"),
        samples=torch.from_numpy(array("samples")),
        seeds=array("seeds"),
        costs=CostBreakdown(tensors("cost", "costs")),
        metrics=tensors("metric", "metrics"),
        weights=torch.from_numpy(array("weights")),
        mean_costs=CostBreakdown(tensors("mean_cost", "mean_costs")),
        mean_metrics=tensors("mean_metric", "mean_metrics"),
        torch_rng=torch.from_numpy(array("torch_rng")),
        numpy_rng=numpy_rng,
    )


def load_records(folder: str | os.PathLike[str]) -> list[UpdateRecord]:
    """The complete records 0, 1, ... of a session folder, in order (stops at the first gap)."""
    root = Path(folder)
    records = []
    while (root / _folder_name(len(records)) / RECORD_FILE).is_file():
        records.append(load_record(root / _folder_name(len(records)) / RECORD_FILE))
    return records


class LearningSession:
    """A resumable learning session in a folder (see the module docstring).

    Opening a folder that holds a session of the same description resumes it; an empty or new
    folder starts one from ``distribution`` and ``seed``.

    Args:
        folder: the session folder.
        distribution: the initial search distribution.
        updater: the update rule.
        evaluator: scores samples (kinematic or physical mode).
        samples_per_update: ``B``.
        seed: seeds the session's torch and numpy generators.
        description: further plain data describing the session (e.g. the config without its
            number of updates), stored and compared on resume.

    Raises:
        SessionError: the folder holds a session with another description.
        FileFormatError: a corrupt session or record file.
    """

    def __init__(
        self,
        folder: str | os.PathLike[str],
        distribution: GaussianDistribution,
        updater: Updater,
        evaluator: Evaluator,
        samples_per_update: int,
        seed: int,
        description: Mapping[str, Any] | None = None,
    ) -> None:
        self.folder = Path(folder)
        self.updater = updater
        self.evaluator = evaluator
        self.samples_per_update = check_count(
            "samples_per_update", samples_per_update, SessionError
        )
        self._generator, self._rng = generators(seed)
        self.identity = json.loads(
            json.dumps(
                {
                    "kind": SESSION_KIND,
                    "version": FILE_VERSION,
                    "updater": updater.name,
                    "parameters": updater.parameters(),
                    "samples_per_update": self.samples_per_update,
                    "seed": seed,
                    "size": distribution.size,
                    "initial": distribution.to_arrays()["mean"].tolist(),
                    "initial_covariance": distribution.to_arrays()["covariance"].tolist(),
                    "description": dict(description or {}),
                }
            )
        )
        self.folder.mkdir(parents=True, exist_ok=True)
        for stale in self.folder.glob(".update_*.partial"):
            shutil.rmtree(stale, ignore_errors=True)
        self._check_identity()
        self.records = load_records(self.folder)
        if self.records:
            last = self.records[-1]
            self._generator.set_state(last.torch_rng)
            self._rng.bit_generator.state = last.numpy_rng
        else:
            first = initial_record(distribution, updater, evaluator, self._generator, self._rng)
            save_record(self.folder, first)
            self.records = [first]

    def _check_identity(self) -> None:
        path = self.folder / SESSION_FILE
        if not path.exists():
            atomic_write_text(path, json.dumps(self.identity, indent=1) + "\n")
            return
        try:
            stored = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError) as exc:
            raise FileFormatError(f"{path}: unreadable session description ({exc})") from exc
        if stored != self.identity:
            differing = sorted(
                key
                for key in set(stored) | set(self.identity)
                if stored.get(key) != self.identity.get(key)
            )
            raise SessionError(
                f"{self.folder} holds another session (fields {', '.join(differing)} differ); "
                "use a new output folder or the same configuration"
            )

    @property
    def completed(self) -> int:
        """Updates done so far."""
        return len(self.records) - 1

    @property
    def distribution(self) -> GaussianDistribution:
        """The current distribution."""
        return self.records[-1].distribution

    def run(
        self, updates: int, on_update: Callable[[UpdateRecord], None] | None = None
    ) -> list[UpdateRecord]:
        """Run until ``updates`` updates are done (none if they already are).

        Returns:
            All records 0 to ``max(updates, completed)``.
        """
        check_count("updates", updates, SessionError, minimum=0)
        while self.completed < updates:
            record = next_record(
                self.records[-1],
                self.updater,
                self.evaluator,
                self.samples_per_update,
                self._generator,
                self._rng,
            )
            save_record(self.folder, record)
            self.records.append(record)
            if on_update is not None:
                on_update(record)
        return list(self.records)


def learning_curve(records: Sequence[UpdateRecord]) -> dict[str, np.ndarray]:
    """Cost components and total of the mean after 0, 1, ... updates, each (len(records),)."""
    names = list(records[0].mean_costs.components)
    curve = {
        name: np.array([float(r.mean_costs.components[name][0]) for r in records]) for name in names
    }
    curve["total"] = np.array([r.mean_cost for r in records])
    return curve
