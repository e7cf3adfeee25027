"""The shipped training logs of a run: its validations, its budget, how much it still moved at the end.

Each shipped run has ``<name>_train_log.csv`` and ``<name>_val_log.csv`` beside its checkpoint
(``naming.SHIPPED_FILES``): ``training_log`` reads them, ``training_summary`` gives the budget and the
validation ``best.pt`` holds, ``late_trend`` the change over its last validations.
"""

from __future__ import annotations

import csv
import json
import math
from typing import Any

from mibe_lab.checkpoint import improves
from mibe_lab.config import LEGACY
from mibe_lab.naming import shipped_file


def training_log(scene: str, name: str, which: str = "val") -> list[dict[str, str]]:
    """The shipped ``train`` or ``val`` log of checkpoint ``name`` (empty when not shipped)."""
    if which not in ("train", "val"):
        raise ValueError(f"which={which!r}; allowed: 'train', 'val'")
    path = shipped_file(scene, name, which)
    if not path.exists():
        return []
    with path.open() as handle:
        return list(csv.DictReader(handle))


def training_summary(scene: str, name: str) -> dict[str, Any]:
    """How checkpoint ``name`` was trained: episodes, env steps, updates, wall time, best validation.

    The shipped weights are those of the best validation evaluation (``best_*`` fields).
    """
    train, val = training_log(scene, name, "train"), training_log(scene, name, "val")
    if not train or not val:
        raise FileNotFoundError(f"no shipped training logs for {scene}/{name}")
    config = json.loads(shipped_file(scene, name, "config").read_text())
    rule = config["train"].get("checkpoint_select", LEGACY["train"]["checkpoint_select"])
    best, best_success, best_time = val[0], -math.inf, math.inf
    for row in val:  # the validation best.pt holds, by the run's own rule
        time_s = float(row["nav_time"]) if math.isfinite(float(row["nav_time"])) else math.inf
        if improves(float(row["success_rate"]), time_s, best_success, best_time, rule):
            best, best_success, best_time = row, float(row["success_rate"]), time_s
    last = train[-1]
    return {
        "name": name,
        "method": config["method"],
        "seed": config["seed"],
        "episodes": int(last["episode"]),
        "env_steps": int(last["env_steps"]),
        "updates": int(last["updates"]),
        "wall_min": float(last["wall_s"]) / 60,
        "best_val_success": float(best["success_rate"]),
        "best_episode": int(best["episode"]),
        "best_wall_min": float(best["wall_s"]) / 60,
        "multi_interaction": config["net"]["multi_interaction"],
        "reward": config["reward"]["kind"],
    }


def late_trend(scene: str, name: str, k: int = 5) -> dict[str, Any]:
    """How much checkpoint ``name``'s validation still moved at the end of its run.

    From its shipped validation log (the validation crowds only): the mean success rate and
    navigation time of the last ``k`` validations minus those of the ``k`` before; ``before`` and
    ``last`` name the first and last episode of each window, as the log has them. A run still
    improving shows a positive success change or a negative time change. Times are means over
    each validation's successes (validations without one are left out of the time means).

    Raises:
        ValueError: ``k`` < 1, or fewer than ``2 * k`` validations shipped.
        FileNotFoundError: no shipped validation log.
    """
    if k < 1:
        raise ValueError(f"k={k}; allowed: an integer >= 1")
    val = training_log(scene, name, "val")
    if not val:
        raise FileNotFoundError(f"no shipped validation log for {scene}/{name}")
    if len(val) < 2 * k:
        raise ValueError(f"{scene}/{name} has {len(val)} validations; k={k} needs at least {2 * k}")

    def means(rows: list[dict[str, str]]) -> tuple[float, float]:
        times = [float(r["nav_time"]) for r in rows if math.isfinite(float(r["nav_time"]))]
        success = sum(float(r["success_rate"]) for r in rows) / len(rows)
        return success, (sum(times) / len(times) if times else math.nan)

    (s_before, t_before), (s_last, t_last) = means(val[-2 * k : -k]), means(val[-k:])
    return {
        "name": name,
        "success_change": s_last - s_before,
        "time_change": t_last - t_before,
        "before": (int(val[-2 * k]["episode"]), int(val[-k - 1]["episode"])),
        "last": (int(val[-k]["episode"]), int(val[-1]["episode"])),
    }
