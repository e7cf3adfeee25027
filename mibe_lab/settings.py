"""Run-wide switches read from the environment, in one place.

``MIBE_LAB_FAST=1`` (set by CI) shrinks episode counts and training budgets so every notebook runs in
about a minute; full-scale numbers then come from the artefacts shipped in ``data/``.
"""

from __future__ import annotations

import os
from pathlib import Path

FAST: bool = os.environ.get("MIBE_LAB_FAST", "0").strip().lower() in {"1", "true", "yes"}
"""True when the fast (smoke) mode is on."""

DATA_DIR: Path = Path(__file__).resolve().parent.parent / "data"
"""The repository's shipped artefacts (checkpoints, tables, figures)."""


def fast_or(full: int, fast: int) -> int:
    """Return ``fast`` in fast mode, else ``full`` (episode counts, training budgets)."""
    return fast if FAST else full


TORCH_THREADS: int = int(os.environ.get("MIBE_LAB_THREADS", "1"))
"""Threads torch may use for training/evaluation (``MIBE_LAB_THREADS``; default 1). Small networks
run fastest on one thread, and several threads per process on a 2-core machine thrash when more
than one process runs."""
