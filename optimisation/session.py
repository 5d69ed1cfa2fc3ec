"""A resumable learning session in a folder: the update loop with every record on disk.

:class:`LearningSession` runs the steps of :mod:`optimisation.loop` and writes each record to the
session folder (:mod:`optimisation.session_files`) before the next update. Reopening the folder
reloads the complete records and continues from the last one with the stored torch and numpy RNG
states, which reproduces an uninterrupted run bit for bit (evaluation being deterministic).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from optimisation.distributions import GaussianDistribution
from optimisation.errors import SessionError, check_count
from optimisation.evaluation import Evaluator
from optimisation.loop import generators, initial_record, next_record
from optimisation.records import UpdateRecord
from optimisation.session_files import (
    check_session_file,
    load_records,
    remove_partial_records,
    save_record,
    session_identity,
)
from optimisation.updaters.base import Updater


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
        self.identity = session_identity(
            updater, self.samples_per_update, seed, distribution, description
        )
        self.folder.mkdir(parents=True, exist_ok=True)
        remove_partial_records(self.folder)
        check_session_file(self.folder, self.identity)
        self.records = load_records(self.folder)
        if self.records:
            last = self.records[-1]
            self._generator.set_state(last.torch_rng)
            self._rng.bit_generator.state = last.numpy_rng
        else:
            first = initial_record(distribution, updater, evaluator, self._generator, self._rng)
            save_record(self.folder, first)
            self.records = [first]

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
