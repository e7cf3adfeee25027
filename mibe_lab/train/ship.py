"""Publish a finished run into ``data/``: a small checkpoint plus its config, logs and curve.

``data/checkpoints/<scene>/<method>.pt`` (acting weights only, see ``export_checkpoint``),
``<method>.json`` (the run's config.json: full config, seed, version, commit),
``<method>_train_log.csv`` (every ``settings.SHIPPED_LOG_EVERY``-th episode and the last) /
``<method>_val_log.csv`` and ``data/figures/learning_curves/
<scene>_<method>.png``.
"""

from __future__ import annotations

import shutil
from pathlib import Path

from mibe_lab import settings
from mibe_lab.checkpoint import export_checkpoint
from mibe_lab.naming import checkpoints_dir


def copy_log(src: Path, dst: Path, every: int = 1) -> None:
    """Copy a CSV log without repeated rows, keeping every ``every``-th data row and the last.

    Repeated rows (equal to the row before them) are re-validations of the same weights when a
    finished run was resumed. The last row carries the run's totals (episodes, updates, wall
    time), which the tables read.
    """
    if not isinstance(every, int) or every < 1:
        raise ValueError(f"every={every!r}; must be an int >= 1")
    kept: list[str] = []
    with src.open(newline="") as handle:  # newline="": csv's \r\n kept as written
        lines = handle.read().splitlines(keepends=True)
    for line in lines:
        if not kept or line != kept[-1]:
            kept.append(line)
    head, body = kept[:1], kept[1:]
    kept = head + [r for i, r in enumerate(body) if i % every == every - 1 or i == len(body) - 1]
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
    folder = checkpoints_dir(scene, data)
    folder.mkdir(parents=True, exist_ok=True)
    target = export_checkpoint(run / checkpoint, folder / f"{method}.pt")
    if (run / "config.json").exists():
        _copy(run / "config.json", folder / f"{method}.json")
    for src, every in (("train_log.csv", settings.SHIPPED_LOG_EVERY), ("val_log.csv", 1)):
        if (run / src).exists():
            copy_log(run / src, folder / f"{method}_{src}", every)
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
