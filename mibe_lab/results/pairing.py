"""Paired comparisons of two methods: training seed k of one against seed k of the other, per crowd.

``seed_runs`` finds a method's runs in the per-episode outcomes, ``paired_differences`` their
differences on each test crowd both met, and ``paired`` the estimate with ``stats.paired_interval``.
ORCA, not trained, meets every seed of the other method with its one run.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mibe_lab.config import EnvConfig
from mibe_lab.naming import SEEDS, run_name
from mibe_lab.results.files import Job
from mibe_lab.stats import paired_interval


def seed_runs(episodes: dict, scene: str, name: str, planning: bool | None = None) -> dict[int, str]:
    """Training seed -> row label in ``episodes`` of ``name``'s runs (``<name>_seed<k>``).

    ORCA is not trained: its one row stands for every seed.
    """
    if name == "orca":
        return dict.fromkeys(SEEDS, "orca") if "orca" in episodes else {}
    labels = {k: Job(scene, run_name(name, k), planning).label for k in SEEDS}
    return {k: label for k, label in labels.items() if label in episodes}


METRICS = ("success", "collision", "time", "safety", "separation")
"""What ``paired_differences`` can compare."""


def episode_safety(episode: dict, time_step: float = EnvConfig().time_step) -> float:
    """One episode's safety rate: its share of steps with every human beyond ``d_safe``.

    Raises:
        ValueError: the episode has no ``unsafe_steps`` (results written before they were stored).
    """
    if episode.get("unsafe_steps") is None:
        raise ValueError("this episodes file has no unsafe_steps column; evaluate it again")
    steps = max(round(episode["time"] / time_step), 1)
    return 1.0 - episode["unsafe_steps"] / steps


def paired_differences(
    episodes: dict,
    runs_a: dict[int, str],
    runs_b: dict[int, str],
    metric: str,
    time_step: float = EnvConfig().time_step,
) -> dict[int, np.ndarray]:
    """Per training seed that both have, the differences A - B on each test crowd both met.

    ``metric``: ``"success"`` (1 for a success, else 0: every crowd), ``"collision"`` (1 for a
    collision, else 0: every crowd), ``"time"`` (navigation
    time: only the crowds where both runs succeeded), ``"safety"`` (the episode's share of steps
    with every human beyond ``d_safe``: every crowd) or ``"separation"`` (the episode's minimum
    separation, m: every crowd). Crowds are matched by their seed.
    """
    if metric not in METRICS:
        raise ValueError(f"metric={metric!r}; allowed: {', '.join(map(repr, METRICS))}")
    out = {}
    for k in sorted(runs_a.keys() & runs_b.keys()):
        a = {e["seed"]: e for e in episodes[runs_a[k]]}
        b = {e["seed"]: e for e in episodes[runs_b[k]]}
        crowds = sorted(a.keys() & b.keys())
        if metric in ("success", "collision"):
            d = [float(a[c]["outcome"] == metric) - float(b[c]["outcome"] == metric) for c in crowds]
        elif metric == "time":
            both = [c for c in crowds if a[c]["outcome"] == b[c]["outcome"] == "success"]
            d = [a[c]["time"] - b[c]["time"] for c in both]
        elif metric == "safety":
            d = [episode_safety(a[c], time_step) - episode_safety(b[c], time_step) for c in crowds]
        else:
            d = [a[c]["min_separation"] - b[c]["min_separation"] for c in crowds]
        out[k] = np.array(d, dtype=float)
    return out


@dataclass(frozen=True)
class Paired:
    """A paired comparison: estimate, interval at ``level``, seeds and pairs it used.

    ``seed_means`` holds each seed's mean difference: its spread is what ``stats.seeds_to_resolve``
    plans with.
    """

    estimate: float
    interval: tuple[float, float]
    seeds: int
    pairs: int
    seed_means: tuple[float, ...] = ()
    level: float = 0.95

    @property
    def seed_sd(self) -> float:
        """Sample standard deviation of the seeds' mean differences (nan with fewer than two)."""
        return float(np.std(self.seed_means, ddof=1)) if len(self.seed_means) > 1 else float("nan")

    def text(self, digits: int = 3, signed: bool = False) -> str:
        """``estimate [lo, hi] (k seeds, n pairs)``."""
        value = f"{self.estimate:+.{digits}f}" if signed else f"{self.estimate:.{digits}f}"
        lo, hi = self.interval
        return f"{value} [{lo:.{digits}f}, {hi:.{digits}f}] ({seed_count(self.seeds)}, {self.pairs} pairs)"


def seed_count(k: int) -> str:
    """``1 seed``, ``3 seeds``."""
    return f"{k} seed" if k == 1 else f"{k} seeds"


def paired(
    episodes: dict, runs_a: dict[int, str], runs_b: dict[int, str], metric: str, level: float = 0.95
) -> Paired:
    """``paired_differences`` of A - B with ``paired_interval``'s estimate and interval at ``level``."""
    diffs = list(paired_differences(episodes, runs_a, runs_b, metric).values())
    estimate, interval = paired_interval(diffs, level=level)
    used = [d for d in diffs if len(d)]
    means = tuple(float(d.mean()) for d in used)
    return Paired(estimate, interval, len(used), sum(len(d) for d in used), means, level)


def pooled(episodes: dict, runs: dict[int, str]) -> tuple[float, float]:
    """Success rate and mean navigation time over every episode of ``runs`` (each run once)."""
    eps = [e for label in dict.fromkeys(runs.values()) for e in episodes[label]]
    times = [e["time"] for e in eps if e["outcome"] == "success"]
    success = len(times) / len(eps) if eps else float("nan")
    return success, (float(np.mean(times)) if times else float("nan"))
