"""The files the bad-input cases read: garbage, truncated, foreign and unwritable ones.

:func:`scratch_files` writes them into a scratch folder and returns the placeholders the table's
arguments use (``{garbage_zip}``, ``{readonly}``, ...) with the paths they stand for.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[2]
POLICY = ROOT / "configs" / "policies" / "ppo_options.zip"
"""A committed policy checkpoint (options env), whose sidecar the corrupt copies keep."""
LOW_LEVEL_CONFIG = ROOT / "configs" / "train" / "sac_her_lowlevel.yaml"
OPTIONS_CONFIG = ROOT / "configs" / "train" / "ppo_options.yaml"
OPTIMISATION_CONFIG = ROOT / "configs" / "optimisation" / "grasp_kinematic.yaml"
DEMONSTRATION = ROOT / "configs" / "demonstrations" / "iiwa14" / "grasp.npz"
ROOT_ONLY_READONLY = Path("/sys")
"""A folder nobody may create files in, root included (sysfs): the read-only folder of the
cases where permissions do not bind (running as root)."""
GARBAGE = b"\x00this is not the file you are looking for\xff\n" * 8
"""Bytes of no format."""
MINIMAL_COMPARISON = {
    "benchmark": "compare_strategies",
    "grid": {"conditions": {"none": 0.0}, "seeds": [0]},
    "cells": [],
    "episodes": [],
    "machine": {"platform": "test", "cpu_count": 1, "workers": 1, "python": "3"},
    "command": [],
}
"""The smallest document ``benchmarks.readme_results`` accepts (a table without rows)."""


def _half(source: Path, target: Path) -> str:
    """Write the first half of ``source`` to ``target``."""
    data = source.read_bytes()
    target.write_bytes(data[: len(data) // 2])
    return str(target)


def _checkpoint(folder: Path, name: str, archive: bytes | None, sidecar: str | None) -> str:
    """A checkpoint ``<name>.zip`` holding ``archive`` (None: none) beside the sidecar text
    ``sidecar`` (None: none)."""
    path = folder / f"{name}.zip"
    if archive is not None:
        path.write_bytes(archive)
    if sidecar is not None:
        path.with_suffix(".json").write_text(sidecar)
    return str(path)


def _readonly(folder: Path) -> str:
    """A folder that cannot be written into: read-only by its mode, or sysfs for root."""
    if os.geteuid() == 0:
        return str(ROOT_ONLY_READONLY)
    path = folder / "readonly"
    path.mkdir()
    path.chmod(0o555)
    return str(path)


def scratch_files(folder: Path) -> dict[str, str]:
    """Write the cases' files into ``folder`` (an empty folder); return the placeholders.

    Returns:
        Placeholder name → path (or value): ``tmp`` (the folder), ``file`` (a plain file, for
        paths under a file), ``dir`` (an existing folder), ``readonly``, ``configs`` (the
        repository's), ``policy`` (a good checkpoint), the checkpoints ``garbage_zip``,
        ``truncated_zip``, ``no_sidecar_zip``, ``bad_sidecar_zip`` and ``low_level_zip`` (a
        policy of the low-level env), ``garbage_npz``, ``truncated_npz``, ``garbage_yaml``,
        ``list_yaml`` (valid YAML, not a mapping), ``garbage_json``, ``truncated_json``,
        ``other_json`` (another benchmark's output), ``incomplete_json``, ``comparison_json``
        (a minimal compare_strategies output), ``plain_md`` (a README without the results
        markers), ``train_unwritable`` and ``optimise_unwritable`` (valid configs whose output
        lies under a plain file).
    """
    files: dict[str, str] = {"tmp": str(folder), "configs": str(ROOT / "configs")}
    plain = folder / "plain.txt"
    plain.write_text("a plain file\n")
    files["file"] = str(plain)
    (folder / "existing").mkdir()
    files["dir"] = str(folder / "existing")
    files["readonly"] = _readonly(folder)
    files["policy"] = str(POLICY)
    sidecar = POLICY.with_suffix(".json").read_text()
    archive = POLICY.read_bytes()
    files["garbage_zip"] = _checkpoint(folder, "garbage", GARBAGE, sidecar)
    files["truncated_zip"] = _checkpoint(folder, "truncated", archive[: len(archive) // 2], sidecar)
    files["no_sidecar_zip"] = _checkpoint(folder, "lonely", archive, None)
    files["bad_sidecar_zip"] = _checkpoint(folder, "bad_sidecar", archive, "{not json")
    low_level = json.loads(sidecar)
    low_level["config"] = yaml.safe_load(LOW_LEVEL_CONFIG.read_text())
    files["low_level_zip"] = _checkpoint(folder, "low_level", archive, json.dumps(low_level))
    (folder / "garbage.npz").write_bytes(GARBAGE)
    files["garbage_npz"] = str(folder / "garbage.npz")
    files["truncated_npz"] = _half(DEMONSTRATION, folder / "truncated.npz")
    (folder / "garbage.yaml").write_text("version: [1\n  kind: {oops\n")
    files["garbage_yaml"] = str(folder / "garbage.yaml")
    (folder / "list.yaml").write_text("- just\n- a list\n")
    files["list_yaml"] = str(folder / "list.yaml")
    (folder / "garbage.json").write_bytes(GARBAGE)
    files["garbage_json"] = str(folder / "garbage.json")
    comparison = folder / "comparison.json"
    comparison.write_text(json.dumps(MINIMAL_COMPARISON, indent=1))
    files["comparison_json"] = str(comparison)
    files["truncated_json"] = _half(comparison, folder / "truncated.json")
    (folder / "other.json").write_text(json.dumps({"benchmark": "planning"}))
    files["other_json"] = str(folder / "other.json")
    (folder / "incomplete.json").write_text(json.dumps({"benchmark": "compare_strategies"}))
    files["incomplete_json"] = str(folder / "incomplete.json")
    (folder / "plain.md").write_text("# a README without the results markers\n")
    files["plain_md"] = str(folder / "plain.md")
    train = yaml.safe_load(OPTIONS_CONFIG.read_text())
    train["output"] = str(plain / "runs")
    (folder / "train_unwritable.yaml").write_text(yaml.safe_dump(train))
    files["train_unwritable"] = str(folder / "train_unwritable.yaml")
    optimise = yaml.safe_load(OPTIMISATION_CONFIG.read_text())
    optimise["source"] = {name: str(ROOT / path) for name, path in optimise["source"].items()}
    optimise["output"] = str(plain / "optimisation")
    (folder / "optimise_unwritable.yaml").write_text(yaml.safe_dump(optimise))
    files["optimise_unwritable"] = str(folder / "optimise_unwritable.yaml")
    return files


def remove_scratch(folder: Path) -> None:
    """Remove ``folder`` and everything in it (read-only parts included)."""
    readonly = folder / "readonly"
    if readonly.exists():
        readonly.chmod(0o755)
    shutil.rmtree(folder, ignore_errors=True)
