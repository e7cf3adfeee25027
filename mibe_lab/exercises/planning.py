"""Self-check for notebook 08: one blend of eq. 25 (``tree_search.plan``, ``blend="paper"``)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from mibe_lab.exercises.checks import Case, run_cases


def reference_blend(
    q: float, reward: float, child_value: float, depth: int, gamma_bar: float, terminal: bool
) -> float:
    """``Q^d = Q / d + (d - 1) / d * (r + gamma_bar * V)``; a terminal step keeps ``r`` alone; ``Q^1 = Q``."""
    future = 0.0 if terminal else gamma_bar * child_value
    return q / depth + (depth - 1) / depth * (reward + future)


def check_eq25_blend(fn: Callable) -> bool:
    """Check ``fn(q, reward, child_value, depth, gamma_bar, terminal) -> float``, eq. 25 at one edge."""
    ref = reference_blend
    hand = [
        ((1.0, 0.1, 2.0, 5, 0.9, False), "d = 5: 1/5 * 1 + 4/5 * (0.1 + 0.9 * 2) = 1.72"),
        ((0.7, 0.3, -1.0, 1, 0.9, False), "d = 1 degenerates to the plain Q"),
        ((1.0, -0.25, 2.0, 3, 0.9, True), "a terminal step (collision) contributes its reward alone"),
        ((0.4, 0.0, 1.0, 2, 0.5, False), "d = 2: the halves (Q + r + gamma_bar V) / 2"),
    ]
    cases = [Case(args, ref(*args), hint) for args, hint in hand]
    rng = np.random.default_rng(8)
    for _ in range(20):
        args = (
            float(rng.normal()),
            float(rng.normal(0, 0.2)),
            float(rng.normal()),
            int(rng.integers(1, 7)),
            float(rng.uniform(0.8, 1.0)),
            bool(rng.random() < 0.2),
        )
        cases.append(Case(args, ref(*args), "a random case"))
    return run_cases(fn, cases)
