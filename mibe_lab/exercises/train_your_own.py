"""Self-check for notebook 16: which validation a run's ``best.pt`` holds."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from mibe_lab.checkpoint import improves
from mibe_lab.exercises.checks import Case, run_cases


def reference_kept_episode(episodes, successes, nav_times) -> int:
    """The episode of the validation ``success_then_time`` keeps (``checkpoint.improves``, in order)."""
    kept, best_success, best_time = -1, -math.inf, math.inf
    for episode, success, nav_time in zip(episodes, successes, nav_times, strict=True):
        if improves(success, nav_time, best_success, best_time, "success_then_time"):
            kept, best_success, best_time = int(episode), success, nav_time
    return kept


def check_kept_episode(fn: Callable) -> bool:
    """Check ``fn(episodes, successes, nav_times) -> int``: the validation ``best.pt`` comes from."""
    ref = reference_kept_episode
    inf = math.inf
    hand = [
        (([250, 500, 750], [0.5, 0.9, 0.8], [13.0, 12.0, 11.0]), "the highest success wins, not the last"),
        (([250, 500, 750], [0.9, 0.9, 0.9], [12.0, 11.5, 11.8]), "equal success: the shorter time (500)"),
        (([250, 500], [0.9, 0.9], [12.0, 12.0]), "an exact tie keeps the earlier checkpoint"),
        (([250, 500], [0.0, 0.0], [inf, inf]), "no success yet: time inf; the first validation is kept"),
        (([250, 500, 750], [1.0, 0.99, 1.0], [12.5, 11.0, 12.4]), "success first: 0.99 in 11 s loses"),
    ]
    cases = [Case(args, ref(*args), hint) for args, hint in hand]
    rng = np.random.default_rng(16)
    for _ in range(15):
        n = int(rng.integers(1, 40))
        episodes = list(range(250, 250 * (n + 1), 250))
        successes = list(np.round(rng.choice([0.9, 0.95, 0.97, 1.0], n), 2))
        times = list(np.round(rng.uniform(11, 13, n), 1))
        cases.append(Case((episodes, successes, times), ref(episodes, successes, times), "a random run"))
    return run_cases(fn, cases)
