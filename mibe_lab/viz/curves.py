"""Learning curves: running training success and validation success, of a run folder or shipped logs."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np


def read_log(path: Path) -> list[dict[str, str]]:
    """Rows of a CSV log (empty if the file does not exist)."""
    if not path.exists():
        return []
    with path.open() as handle:
        return list(csv.DictReader(handle))


def running_success(train: list[dict[str, str]], window: int = 100) -> tuple[np.ndarray, np.ndarray]:
    """Episode numbers and the running mean of training success over ``window`` episodes."""
    if window < 1:
        raise ValueError(f"window={window!r}; must be >= 1")
    if not train:
        return np.zeros(0, int), np.zeros(0)
    ep = np.array([int(r["episode"]) for r in train])
    ok = np.array([r["outcome"] == "success" for r in train], float)
    width = min(window, len(ok))
    return ep[width - 1 :], np.convolve(ok, np.ones(width) / width, "valid")


def plot_logs(
    train: list[dict[str, str]],
    val: list[dict[str, str]],
    ax,
    *,
    window: int = 100,
    label: str = "",
    color=None,
) -> None:
    """Draw running training success (thin) and validation success (dots) of one run on ``ax``."""
    prefix = f"{label}: " if label else ""
    if train:
        ep, rate = running_success(train, window)
        ax.plot(
            ep,
            rate,
            lw=1,
            color=color,
            alpha=0.6 if label else 1.0,
            label=f"{prefix}training success (running {min(window, len(train))})",
        )
    if val:
        ax.plot(
            [int(r["episode"]) for r in val],
            [float(r["success_rate"]) for r in val],
            "o-",
            ms=3,
            color=color,
            label=f"{prefix}validation success",
        )
    ax.set_xlabel("training episode")
    ax.set_ylabel("success rate")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize=7)


def plot_learning_curve(run: str | Path, ax=None, window: int = 100) -> Path | None:
    """Plot ``train_log.csv`` / ``val_log.csv`` of ``run``; saves ``learning_curve.png`` if no ``ax``.

    Without ``ax`` it draws on a bare ``Figure`` (no pyplot), so the caller's backend and open
    figures are untouched (a notebook keeps its inline plots while a run trains).
    """
    from matplotlib.figure import Figure

    run = Path(run)
    train = read_log(run / "train_log.csv")
    val = read_log(run / "val_log.csv")
    if not train and not val:
        return None
    own = ax is None
    if own:
        fig = Figure(figsize=(6, 3.5))
        ax = fig.subplots()
    plot_logs(train, val, ax, window=window)
    if not own:
        return None
    path = run / "learning_curve.png"
    tmp = run / "learning_curve.tmp.png"
    fig.tight_layout()
    fig.savefig(tmp, dpi=120)
    tmp.replace(path)
    return path
