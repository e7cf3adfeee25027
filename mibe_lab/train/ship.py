"""Publish a finished run into ``data/``: a small checkpoint plus its config, logs and curve.

``data/checkpoints/<scene>/<method>.pt`` (acting weights only, see ``export_checkpoint``),
``<method>.json`` (the run's config.json: full config, seed, version, commit),
``<method>_train_log.csv`` / ``<method>_val_log.csv`` and ``data/figures/learning_curves/
<scene>_<method>.png``.
"""

from __future__ import annotations

import shutil
from pathlib import Path

from mibe_lab import settings
from mibe_lab.checkpoint import export_checkpoint


def _copy_log(src: Path, dst: Path) -> None:
    """Copy a CSV log, dropping rows that repeat the row before them exactly.

    Such rows are re-validations of the same weights when a finished run was resumed.
    """
    kept: list[str] = []
    with src.open(newline="") as handle:  # newline="": csv's \r\n kept as written
        lines = handle.read().splitlines(keepends=True)
    for line in lines:
        if not kept or line != kept[-1]:
            kept.append(line)
    tmp = dst.with_suffix(".csv.tmp")
    with tmp.open("w", newline="") as handle:
        handle.write("".join(kept))
    tmp.replace(dst)


def ship_run(
    run: str | Path, scene: str, method: str, data_dir: Path | None = None, checkpoint: str = "best.pt"
) -> Path:
    """Copy run folder ``run`` into ``data_dir`` (default ``settings.DATA_DIR``); returns the .pt."""
    run, data = Path(run), Path(data_dir or settings.DATA_DIR)
    if not (run / checkpoint).exists():
        raise ValueError(f"{run} has no {checkpoint}; train it first (mibe-lab train --out {run})")
    folder = data / "checkpoints" / scene
    folder.mkdir(parents=True, exist_ok=True)
    target = export_checkpoint(run / checkpoint, folder / f"{method}.pt")
    for src, dst in (
        ("config.json", f"{method}.json"),
        ("train_log.csv", f"{method}_train_log.csv"),
        ("val_log.csv", f"{method}_val_log.csv"),
    ):
        if (run / src).exists():
            (_copy_log if src.endswith(".csv") else _copy)(run / src, folder / dst)
    if (run / "learning_curve.png").exists():
        curves = data / "figures" / "learning_curves"
        curves.mkdir(parents=True, exist_ok=True)
        _copy(run / "learning_curve.png", curves / f"{scene}_{method}.png")
    return target


def _copy(src: Path, dst: Path) -> None:
    """Copy a file atomically (temp file + rename): a reader never sees half of it."""
    tmp = dst.with_name(dst.name + ".tmp")
    shutil.copyfile(src, tmp)
    tmp.replace(dst)
