"""The episode journal of a run: one JSON line per finished episode, next to the JSON output.

A run appends every finished episode (flushed and synced, so a killed run loses at most the
episode it was writing); the next run with the same output skips the journaled episodes.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable
from pathlib import Path
from typing import IO, Any

from hybrid_env.evaluation import EpisodeRecord, EpisodeRecordError, Key
from hybrid_env.strategies import LEARNED_OPTIONS


def journal_path(output: Path) -> Path:
    """The episode journal next to ``output``: ``OUT.json`` → ``OUT.episodes.jsonl``."""
    return output.with_name(f"{output.stem}.episodes.jsonl")


def read_journal(path: Path) -> dict[Key, EpisodeRecord]:
    """The journaled episodes by key (the first record of a key wins).

    A torn last line (a run killed while writing it) is cut off the file, so that the next
    append starts on a fresh line.

    Raises:
        EpisodeRecordError: a line that is not an episode record (the message names the line).
    """
    if not path.exists():
        return {}
    data = path.read_bytes()
    complete = data.rfind(b"\n") + 1
    if complete < len(data):
        os.truncate(path, complete)
    records: dict[Key, EpisodeRecord] = {}
    for number, line in enumerate(data[:complete].decode("utf-8").splitlines(), start=1):
        if line.strip():
            try:
                record = EpisodeRecord.from_json(json.loads(line))
            except EpisodeRecordError as exc:
                raise EpisodeRecordError(f"{path}, line {number}: {exc}") from exc
            records.setdefault(record.key, record)
    return records


def append_record(handle: IO[str], record: EpisodeRecord) -> None:
    """Append ``record`` to the journal open in ``handle`` as one line, flushed to disk."""
    handle.write(json.dumps(record.to_json()) + "\n")
    handle.flush()
    os.fsync(handle.fileno())


def other_conditions(
    records: Iterable[EpisodeRecord],
    blocks: int,
    bias: tuple[float, float, float],
    checkpoint: str | None,
) -> str | None:
    """How the first of ``records`` run under other conditions than this run's differs from it.

    Args:
        records: the journaled episodes.
        blocks, bias, checkpoint: this run's blocks per patch, perception bias (m, world) and
            ``learned_options`` policy (compared for that strategy's episodes only).

    Returns:
        ``"<name> <found> (this run: <wanted>), ..."``, or None when every record matches.
    """
    for record in records:
        found: dict[str, Any] = {"blocks": record.blocks, "perception bias": record.perception_bias}
        wanted: dict[str, Any] = {"blocks": blocks, "perception bias": bias}
        if record.strategy == LEARNED_OPTIONS:
            found["checkpoint"], wanted["checkpoint"] = record.checkpoint, checkpoint
        differ = [name for name in wanted if found[name] != wanted[name]]
        if differ:
            return ", ".join(f"{n} {found[n]} (this run: {wanted[n]})" for n in differ)
    return None
