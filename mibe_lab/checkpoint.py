"""Checkpoints: written atomically, loaded safely (``weights_only=True``), checked on the way in.

A checkpoint is a plain dict of tensors, numbers and strings (so ``torch.load(weights_only=True)``
accepts it): ``format``, ``config`` (the run's ``ExperimentConfig`` as JSON), ``package_version``,
``git_commit``, ``method``, the model / target / predictor / optimizer state dicts, counters and
RNG states. Writing goes to a temporary file in the same folder, then ``os.replace``: an interrupted
save never leaves a half-written checkpoint behind the name.
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path
from typing import Any

import torch

from mibe_lab import __version__
from mibe_lab.config import CHECKPOINT_SELECT, ExperimentConfig

FORMAT = "mibe_lab.checkpoint/1"
REQUIRED = ("format", "config", "method", "model")


class CheckpointError(ValueError):
    """A checkpoint is missing, corrupt, or does not fit what it is loaded into."""


def git_commit() -> str:
    """The repository's current commit hash, or ``"unknown"`` outside a git checkout."""
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            cwd=Path(__file__).resolve().parent,
            timeout=5,
            check=True,
        )
        return out.stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def save_checkpoint(path: str | Path, payload: dict[str, Any]) -> Path:
    """Atomically write ``payload`` (plus format and provenance fields) to ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    data = {"format": FORMAT, "package_version": __version__, **payload}
    tmp = path.with_name(path.name + ".tmp")
    try:
        torch.save(data, tmp)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def load_checkpoint(path: str | Path, method: str | None = None) -> dict[str, Any]:
    """Load and check a checkpoint; ``method`` (if given) must match the stored one.

    Raises:
        CheckpointError: missing file, unreadable or corrupt data, wrong format, missing fields or
            a method mismatch; the message names the file and the problem.
    """
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"checkpoint {path} does not exist")
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as error:  # torch raises many types for corrupt files
        raise CheckpointError(f"checkpoint {path} is corrupt or not a torch file: {error}") from error
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        found = data.get("format") if isinstance(data, dict) else type(data).__name__
        raise CheckpointError(f"checkpoint {path} has format {found!r}; expected {FORMAT!r}")
    missing = [k for k in REQUIRED if k not in data]
    if missing:
        raise CheckpointError(f"checkpoint {path} lacks fields {missing}")
    if method is not None and data["method"] != method:
        raise CheckpointError(f"checkpoint {path} holds method {data['method']!r}, not {method!r}")
    return data


def checkpoint_config(data: dict[str, Any]) -> ExperimentConfig:
    """The ``ExperimentConfig`` stored in a loaded checkpoint."""
    return ExperimentConfig.from_json(data["config"])


def load_state(module: torch.nn.Module, state: dict[str, Any], what: str, path: str | Path) -> None:
    """``module.load_state_dict(state)`` with a clear error when shapes or keys do not match."""
    try:
        module.load_state_dict(state)
    except RuntimeError as error:
        raise CheckpointError(f"{what} in {path} does not match the network: {error}") from error


SHIPPED_FIELDS = ("config", "method", "git_commit", "model", "predictor", "counters", "best_val")


def export_checkpoint(source: str | Path, target: str | Path) -> Path:
    """Copy the acting parts of a training checkpoint (no optimizer, target net or RNG states).

    Shipped checkpoints in ``data/checkpoints`` are written this way to stay small; they load with
    ``policy_from_checkpoint`` like any other.
    """
    data = load_checkpoint(source)
    return save_checkpoint(target, {k: data[k] for k in SHIPPED_FIELDS if k in data})


def improves(success: float, nav_time: float, best_success: float, best_time: float, rule: str) -> bool:
    """Whether a validation beats the best one so far under ``TrainConfig.checkpoint_select``.

    ``nav_time`` is the mean navigation time of its successes (``inf`` when there are none).
    """
    if rule not in CHECKPOINT_SELECT:
        raise ValueError(f"checkpoint_select={rule!r}; allowed: {CHECKPOINT_SELECT}")
    if success != best_success:
        return success > best_success
    return rule == "success_then_time" and nav_time < best_time
