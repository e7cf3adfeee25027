"""Run-wide switches read from the environment, in one place.

``MIBE_LAB_FAST=1`` (set by CI) shrinks episode counts and training budgets so every notebook runs in
about a minute; full-scale numbers then come from the artefacts shipped in ``data/``.
"""

from __future__ import annotations

import os
from pathlib import Path

FAST: bool = os.environ.get("MIBE_LAB_FAST", "0").strip().lower() in {"1", "true", "yes"}
"""True when the fast (smoke) mode is on."""

REPO_DATA: Path = Path(__file__).resolve().parent.parent / "data"
"""The repository's ``data/`` folder."""


def _data_dir() -> Path:
    raw = os.environ.get("MIBE_LAB_DATA", "").strip()
    if not raw:
        return REPO_DATA
    path = Path(raw).expanduser().resolve()
    if not (path / "checkpoints").is_dir():
        raise ValueError(
            f"MIBE_LAB_DATA={raw!r} has no checkpoints/ folder; it must be a data root "
            f"laid out like {REPO_DATA}"
        )
    return path


def __getattr__(name: str) -> Path:
    """``DATA_DIR``, read when used: ``data/`` or the data root named by ``MIBE_LAB_DATA``.

    The shipped artefacts every reader uses (checkpoints, tables, figures). Read at use, not at
    import, so that a wrong ``MIBE_LAB_DATA`` is the one-line error of the command that needed it
    (``mibe-lab: error: MIBE_LAB_DATA=...``), not a traceback from an import.
    """
    if name == "DATA_DIR":
        return _data_dir()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


SHIPPED_LOG_EVERY: int = 10
"""A shipped ``train_log.csv`` keeps every 10th episode row and the last one (the run folder keeps
all of them), so that the 54 runs of ``mibe_lab.train.plan.PLAN`` fit the repository's size budget;
validation logs are shipped whole."""


FAST_TRAIN: dict[str, int] = {
    "episodes": 40,
    "imitation_episodes": 20,
    "imitation_epochs": 1,
    "warmup_transitions": 100,
    "eval_interval": 20,
    "val_episodes": 10,
    "checkpoint_interval": 10,
    "batch_size": 32,
}
"""``TrainConfig`` fields ``mibe-lab train`` uses in fast mode (flags given on the command line win)."""


def fast_or(full: int, fast: int) -> int:
    """Return ``fast`` in fast mode, else ``full`` (episode counts, training budgets)."""
    return fast if FAST else full


TORCH_THREADS: int = int(os.environ.get("MIBE_LAB_THREADS", "1"))
"""Threads torch may use for training/evaluation (``MIBE_LAB_THREADS``; default 1). Small networks
run fastest on one thread, and several threads per process on a 2-core machine thrash when more
than one process runs."""
