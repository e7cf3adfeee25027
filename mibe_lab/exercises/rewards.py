"""Self-check for notebook 03: the safety term, eq. 21-22 (``rewards.safety_reward``)."""

from __future__ import annotations

from collections.abc import Callable
from types import SimpleNamespace

import numpy as np

from mibe_lab.config import RewardConfig
from mibe_lab.exercises.checks import Case, run_cases
from mibe_lab.inductive_bias.rewards import safety_reward


def reference_safety_reward(separation: np.ndarray, d_safe: float) -> float:
    """``rewards.safety_reward`` of one step that is not a collision, ``separation (N,)`` m."""
    events = SimpleNamespace(
        separation=np.asarray(separation, float)[None], goal_distance=np.zeros(1), collision=np.zeros(1, bool)
    )
    return float(safety_reward(RewardConfig(d_safe=d_safe), events)[0])


def check_safety_reward(fn: Callable) -> bool:
    """Check ``fn(separation (N,), d_safe) -> float``: ``sum_i f(d_i)``, eq. 21-22.

    ``f(d) = d - d_safe`` if ``d <= d_safe``, else 0; ``separation`` holds the surface distances, m.
    """
    ref = reference_safety_reward
    cases = [
        Case((np.array([1.0, 2.0]), 0.2), ref(np.array([1.0, 2.0]), 0.2), "nobody within d_safe: 0"),
        Case(
            (np.array([0.05, 1.0]), 0.2),
            ref(np.array([0.05, 1.0]), 0.2),
            "one human 0.05 m away: 0.05 - 0.2 = -0.15 (a penalty, so negative)",
        ),
        Case(
            (np.array([0.1, 0.15, 3.0]), 0.2),
            ref(np.array([0.1, 0.15, 3.0]), 0.2),
            "every human inside d_safe counts, summed: -0.1 - 0.05",
        ),
    ]
    rng = np.random.default_rng(3)
    for _ in range(20):
        separation, d_safe = rng.uniform(0.0, 0.6, int(rng.integers(1, 11))), float(rng.uniform(0.1, 0.4))
        cases.append(Case((separation, d_safe), ref(separation, d_safe), "a random case"))
    return run_cases(fn, cases)
