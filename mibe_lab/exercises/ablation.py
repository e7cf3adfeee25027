"""Self-check for notebook 12: a discounted return, eq. 4 (``rewards.discounted_terms``)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from mibe_lab.exercises.checks import Case, run_cases


def reference_discounted_return(rewards, gamma_bar: float) -> float:
    """``sum_k gamma_bar**k r_k``, the first step undiscounted (as ``rewards.discounted_terms``)."""
    rewards = np.asarray(rewards, float)
    return float((gamma_bar ** np.arange(len(rewards)) * rewards).sum())


def check_discounted_return(fn: Callable) -> bool:
    """Check ``fn(rewards (T,), gamma_bar) -> float``."""
    ref = reference_discounted_return
    hand = [
        (
            (np.array([1.0, 1.0, 1.0]), 0.5),
            "1 + 0.5 + 0.25: the first reward is not discounted (k starts at 0)",
        ),
        ((np.array([0.0, 0.0, 1.0]), 0.9), "an arrival after two steps is worth 0.9^2"),
        ((np.array([0.2]), 0.9), "one step: its reward"),
    ]
    cases = [Case(args, ref(*args), hint) for args, hint in hand]
    rng = np.random.default_rng(12)
    for _ in range(15):
        args = (rng.normal(0, 0.1, int(rng.integers(1, 120))), float(rng.uniform(0.8, 1.0)))
        cases.append(Case(args, ref(*args), "a random case"))
    return run_cases(fn, cases)
