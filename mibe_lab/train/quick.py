"""Train your own MIBE-DRL in minutes: a short recipe, and the shipped checkpoint's crowds to judge it on.

The campaign's protocol trains 10,000 episodes per run (``train.plan``), most of an hour on a
laptop core. A student who wants a policy of their own needs less: the shipped seed-0 run of
general_dense already passed 0.95 validation success by episode 3,000 (its ``val_log.csv``), while
its exploration was still decaying over 4,000 episodes. ``QUICK`` keeps MIBE-DRL's network, reward,
planning and update ratio and shortens only the schedule: fewer episodes, exploration decayed over
half of them, a validation (and a chance for ``best.pt``) every ``eval_interval`` episodes, and a
wall-clock budget after which the run stops, resumable. It was set on validation crowds only.

``quick_config`` builds the experiment; ``train_quick`` trains it; ``judge`` scores the run's
``best.pt`` and the shipped checkpoint on the same held-out validation crowds (the recipe study's,
``recipe_study.HELD_OUT_OFFSET``: no checkpoint choice of either run looked at them), with the
crowds where the two disagree.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

import numpy as np

from mibe_lab import settings
from mibe_lab.config import ExperimentConfig, scenario_config
from mibe_lab.evaluate import compute_metrics, run_episodes
from mibe_lab.naming import checkpoint_path
from mibe_lab.policies import make_policy
from mibe_lab.train.methods import default_config
from mibe_lab.train.recipe_study import HELD_OUT_OFFSET
from mibe_lab.train.trainer import Trainer

QUICK: dict[str, Any] = {
    "episodes": 2500,
    "epsilon_decay_episodes": 1250,
    "eval_interval": 250,
    "max_minutes": 10.0,
}
"""The short schedule (``TrainConfig`` fields); everything else is MIBE-DRL's default recipe."""
FAST_QUICK: dict[str, Any] = {
    "episodes": 24,
    "epsilon_decay_episodes": 12,
    "eval_interval": 12,
    "val_episodes": 5,
    "checkpoint_interval": 6,
    "warmup_transitions": 64,
    "batch_size": 16,
    "max_minutes": 1.0,
}
"""The same schedule in fast mode (``MIBE_LAB_FAST=1``, CI): a run that only shows the loop works."""
JUDGE_EPISODES = 100
"""Held-out validation crowds the lesson judges a run on."""


def quick_config(scene: str = "general_dense", seed: int = 0, **changes: Any) -> ExperimentConfig:
    """MIBE-DRL's default experiment with the short schedule (``QUICK``, or ``FAST_QUICK`` in fast mode).

    ``changes`` edit further ``TrainConfig`` fields (for example ``max_minutes=5``).
    """
    schedule = {**(FAST_QUICK if settings.FAST else QUICK), **changes}
    return default_config("mibe", scene, seed, **schedule)


def train_quick(
    out: str | Path, config: ExperimentConfig | None = None, *, resume: bool = False
) -> dict[str, Any]:
    """Train ``config`` (default ``quick_config()``) into run folder ``out``; the run's summary.

    The run stops at its episodes or its ``max_minutes``, whichever comes first, and keeps
    ``best.pt`` (chosen on its own validation crowds) and ``last.pt`` (to resume from).
    """
    config = config or quick_config()
    return Trainer(config, Path(out), resume=resume, progress=False).train()


def validations(folder: str | Path) -> tuple[list[int], list[float], list[float]]:
    """``(episodes, successes, nav_times)`` of run ``folder``'s ``val_log.csv``, in order.

    A validation without a success has no navigation time; it is ``inf`` here, as
    ``checkpoint.improves`` compares it.
    """
    path = Path(folder) / "val_log.csv"
    if not path.exists():
        raise FileNotFoundError(f"{path} does not exist: train the run first (train_quick)")
    with path.open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    times = [float(r["nav_time"] or "inf") for r in rows]
    times = [t if math.isfinite(t) else math.inf for t in times]
    return [int(r["episode"]) for r in rows], [float(r["success_rate"]) for r in rows], times


def judge(
    folder: str | Path, scene: str = "general_dense", episodes: int = JUDGE_EPISODES
) -> dict[str, dict[str, Any]]:
    """``best.pt`` of run ``folder`` and the shipped seed-0 MIBE-DRL on the same held-out crowds.

    Returns ``{"yours": metrics, "shipped": metrics, "paired": counts}``: each ``metrics`` is
    ``evaluate.compute_metrics`` plus ``outcomes``; ``paired`` counts the crowds only yours
    succeeds on (``only_yours``), only the shipped one does (``only_shipped``), and both.
    """
    folder = Path(folder)
    best = folder / "best.pt"
    if not best.exists():
        raise FileNotFoundError(f"{best} does not exist: train the run first (train_quick)")
    config = scenario_config(scene)
    out: dict[str, dict[str, Any]] = {}
    for who, path in (("yours", best), ("shipped", checkpoint_path(scene, "mibe"))):
        records = run_episodes(
            make_policy("mibe", config, checkpoint=path), config, episodes, phase="val", seed=HELD_OUT_OFFSET
        )
        out[who] = compute_metrics(records) | {"outcomes": records.outcome.tolist()}
    mine, theirs = (np.asarray(out[w]["outcomes"]) == "success" for w in ("yours", "shipped"))
    out["paired"] = {
        "only_yours": int((mine & ~theirs).sum()),
        "only_shipped": int((theirs & ~mine).sum()),
        "both": int((mine & theirs).sum()),
    }
    return out


def describe(verdict: dict[str, dict[str, Any]]) -> str:
    """``judge``'s result in three lines: each policy's success, collisions and time; the pairs."""
    lines = []
    for who in ("yours", "shipped"):
        m = verdict[who]
        low, high = m["success_rate_ci"]
        lines.append(
            f"{who:8s} success {m['success_rate']:.2f} [{low:.2f}, {high:.2f}], "
            f"collisions {m['collision_rate']:.2f}, time {m['nav_time']:.2f} s"
        )
    p = verdict["paired"]
    lines.append(
        f"crowds only yours solved: {p['only_yours']}, only the shipped one: {p['only_shipped']}, "
        f"both: {p['both']}"
    )
    return "\n".join(lines)
