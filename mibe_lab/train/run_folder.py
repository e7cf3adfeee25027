"""A run folder's files: the CSV logs, and which config changes a resumed run accepts.

``train_log.csv`` has one row per finished training episode (``TRAIN_FIELDS``), ``val_log.csv`` one
per validation (``VAL_FIELDS``). Resuming truncates both to the checkpoint's episode count, since the
rows after it will be produced again.
"""

from __future__ import annotations

import csv
import dataclasses
from pathlib import Path
from typing import Any

from mibe_lab import __version__
from mibe_lab.config import ExperimentConfig

TRAIN_FIELDS = ("episode", "env_steps", "updates", "outcome", "time", "return", "loss", "epsilon", "wall_s")
VAL_FIELDS = (
    "episode",
    "env_steps",
    "updates",
    "success_rate",
    "collision_rate",
    "timeout_rate",
    "nav_time",
    "safe_rate",
    "wall_s",
)


RESUMABLE_CHANGES = ("episodes", "max_minutes", "num_envs")
"""TrainConfig fields a resumed run may change: its budget and how many episodes it collects at once."""


def resumed_config(stored: ExperimentConfig, requested: ExperimentConfig) -> ExperimentConfig:
    """The run's stored config with the requested budget (``RESUMABLE_CHANGES``).

    Raises:
        ValueError: naming every other field where ``requested`` differs from the stored run.
    """
    allowed = {f"train.{k}" for k in RESUMABLE_CHANGES}
    fixed = [name for name in _differences(stored.to_dict(), requested.to_dict()) if name not in allowed]
    if fixed:
        raise ValueError(
            f"cannot resume with a different {', '.join(fixed)}: a resumed run keeps "
            f"its config except {', '.join(RESUMABLE_CHANGES)}"
        )
    budget = {k: getattr(requested.train, k) for k in RESUMABLE_CHANGES}
    return dataclasses.replace(stored, train=dataclasses.replace(stored.train, **budget))


def _differences(old: dict[str, Any], new: dict[str, Any], prefix: str = "") -> list[str]:
    """Dotted names of the leaves where two nested config dicts differ."""
    out = []
    for key, value in old.items():
        if isinstance(value, dict):
            out += _differences(value, new[key], f"{prefix}{key}.")
        elif value != new[key]:
            out.append(prefix + key)
    return out


def read_rows(path: Path) -> list[dict[str, str]]:
    """The rows of a CSV log (none when it does not exist)."""
    if not path.exists():
        return []
    with path.open(newline="") as handle:
        return list(csv.DictReader(handle))


def last_complete_row(path: Path) -> dict[str, str] | None:
    """The last row of a CSV log with every field filled in (None when there is none).

    A run that is training appends to its log, so the last line may be half written; the row
    before it is then the last complete one.
    """
    for row in reversed(read_rows(path)):
        if None not in row and all(v not in (None, "") for v in row.values()):
            return row
    return None


def truncate_log(path: Path, episodes: int) -> None:
    """Drop rows logged after the checkpoint being resumed (they will be produced again)."""
    if not path.exists():
        return
    with path.open() as handle:
        rows = list(csv.DictReader(handle))
        fields = rows[0].keys() if rows else None
    if fields is None:
        return
    kept = [r for r in rows if int(r["episode"]) <= episodes]
    tmp = path.with_suffix(".csv.tmp")
    with tmp.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(fields))
        writer.writeheader()
        writer.writerows(kept)
    tmp.replace(path)


def append_row(path: Path, fields: tuple[str, ...], row: dict[str, Any]) -> None:
    """Append ``row`` to the CSV log ``path`` (header first when the file is new)."""
    new = not path.exists()
    with path.open("a", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=fields, extrasaction="ignore")
        if new:
            writer.writeheader()
        writer.writerow(row)


def package_version() -> str:
    """The installed package's version (recorded in every run's ``config.json``)."""
    return __version__
