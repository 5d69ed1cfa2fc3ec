"""The episode journal of a run: one JSON line per finished episode, next to the JSON output.

A run appends every finished episode as it ends (flushed and synced, so a killed run loses at
most the episode it was writing); the next run with the same output skips the journaled
episodes. The line format is :mod:`hybrid_env.execution.journal`'s.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import IO

from benchmarks.compare_strategies.variations import Variations
from hybrid_env.evaluation import EpisodeRecord, EpisodeRecordError, Key
from hybrid_env.execution import append_json_line, read_json_lines
from hybrid_env.strategies import LEARNED_OPTIONS


def journal_path(output: Path) -> Path:
    """The episode journal next to ``output``: ``OUT.json`` → ``OUT.episodes.jsonl``."""
    return output.with_name(f"{output.stem}.episodes.jsonl")


def read_journal(path: Path) -> dict[Key, EpisodeRecord]:
    """The journaled episodes by key (the first record of a key wins).

    An unfinished last line (a run killed while writing it) is dropped with a warning and cut
    off the file (see :func:`hybrid_env.execution.read_json_lines`).

    Raises:
        JournalError: a line that is not JSON (the message names the file and the line).
        EpisodeRecordError: a line that is not an episode record (the message names the file
            and the line).
    """
    records: dict[Key, EpisodeRecord] = {}
    for number, value in read_json_lines(path):
        if not isinstance(value, dict):
            raise EpisodeRecordError(f"{path}, line {number}: not an episode record: {value!r}")
        try:
            record = EpisodeRecord.from_json(value)
        except EpisodeRecordError as exc:
            raise EpisodeRecordError(f"{path}, line {number}: {exc}") from exc
        records.setdefault(record.key, record)
    return records


def append_record(handle: IO[str], record: EpisodeRecord) -> None:
    """Append ``record`` to the journal open in ``handle`` as one line, flushed and synced."""
    append_json_line(handle, record.to_json())


def other_conditions(
    records: Iterable[EpisodeRecord],
    blocks: int,
    variations: Variations,
    checkpoint: str | None,
) -> str | None:
    """How the first of ``records`` run under other conditions than this run's differs from it.

    Args:
        records: the journaled episodes.
        blocks, variations, checkpoint: this run's blocks per patch, episode variations
            (bias, noise, site yaw, patch seeds) and ``learned_options`` policy (compared for
            that strategy's episodes only).

    Returns:
        ``"<name> <found> (this run: <wanted>), ..."``, or None when every record matches.
    """
    for record in records:
        differ = []
        if record.blocks != blocks:
            differ.append(f"blocks {record.blocks} (this run: {blocks})")
        differ += variations.differences(Variations.of_record(record))
        if record.strategy == LEARNED_OPTIONS and record.checkpoint != checkpoint:
            differ.append(f"checkpoint {record.checkpoint} (this run: {checkpoint})")
        if differ:
            return ", ".join(differ)
    return None
