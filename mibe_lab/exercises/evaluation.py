"""Self-check for notebook 11: a per-episode safety rate with its Wilson interval."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from mibe_lab.exercises.checks import Case, close, run_cases
from mibe_lab.stats import wilson_interval


def reference_episode_safety(min_separation, d_safe: float) -> tuple[float, float, float]:
    """``(rate, low, high)``: the fraction of episodes whose closest approach stays above ``d_safe``."""
    safe = np.asarray(min_separation, float) > d_safe
    return (float(safe.mean()), *wilson_interval(int(safe.sum()), len(safe)))


def check_episode_safety(fn: Callable) -> bool:
    """Check ``fn(min_separation (E,), d_safe) -> (rate, low, high)`` (``stats.wilson_interval``)."""
    ref = reference_episode_safety
    hand = [
        ((np.array([0.5, 0.1, 0.3, 0.25]), 0.2), "3 of 4 episodes stay farther than 0.2 m: 0.75"),
        ((np.array([0.2, 0.5]), 0.2), "exactly d_safe is not safe: strictly farther (> d_safe)"),
        ((np.array([-0.1, 0.4]), 0.2), "a collision (negative separation) is not a safe episode"),
    ]
    cases = [Case(args, ref(*args), hint) for args, hint in hand]
    rng = np.random.default_rng(11)
    for _ in range(15):
        args = (rng.uniform(-0.1, 1.0, int(rng.integers(1, 500))), 0.2)
        cases.append(Case(args, ref(*args), "a random case: the interval is the library's Wilson interval"))
    return run_cases(
        fn, cases, lambda got, want: close(tuple(got) if isinstance(got, (tuple, list)) else got, want)
    )
