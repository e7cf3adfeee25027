"""Learning curves of a run folder: running training success and validation success."""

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


def plot_learning_curve(run: str | Path, ax=None, window: int = 100) -> Path | None:
    """Plot ``train_log.csv`` / ``val_log.csv`` of ``run``; saves ``learning_curve.png`` if no ``ax``."""
    import matplotlib

    if ax is None:
        matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    run = Path(run)
    train = read_log(run / "train_log.csv")
    val = read_log(run / "val_log.csv")
    if not train and not val:
        return None
    own = ax is None
    if own:
        fig, ax = plt.subplots(figsize=(6, 3.5))
    if train:
        ep = np.array([int(r["episode"]) for r in train])
        ok = np.array([r["outcome"] == "success" for r in train], float)
        kernel = np.ones(min(window, len(ok))) / min(window, len(ok))
        ax.plot(ep[len(kernel) - 1:], np.convolve(ok, kernel, "valid"), lw=1,
                label=f"training success (running {len(kernel)})")
    if val:
        ax.plot([int(r["episode"]) for r in val], [float(r["success_rate"]) for r in val], "o-",
                label="validation success")
    ax.set_xlabel("training episode")
    ax.set_ylabel("success rate")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    if not own:
        return None
    path = run / "learning_curve.png"
    tmp = run / "learning_curve.tmp.png"
    fig.tight_layout()
    fig.savefig(tmp, dpi=120)
    plt.close(fig)
    tmp.replace(path)
    return path
