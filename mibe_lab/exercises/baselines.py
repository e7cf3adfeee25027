"""Self-check for notebook 10: CrowdNav's one-step lookahead on a value network."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from mibe_lab.exercises.checks import Case, run_cases


def reference_lookahead(reward, next_value, terminal, gamma_bar: float) -> int:
    """``argmax_a r(s, a) + gamma_bar * V(s'_a)``, the future dropped for actions that end the episode."""
    score = np.asarray(reward, float) + gamma_bar * np.where(terminal, 0.0, np.asarray(next_value, float))
    return int(score.argmax())


def _compare(got, expected) -> str | None:
    if not isinstance(got, (int, np.integer)):
        return f"returned {got!r}; expected an action index (int)"
    return None if int(got) == expected else f"returned {int(got)}; expected {expected}"


def check_lookahead_action(fn: Callable) -> bool:
    """Check ``fn(reward (A,), next_value (A,), terminal (A,) bool, gamma_bar) -> int``."""
    ref = reference_lookahead
    hand = [
        (
            (np.array([0.0, 0.0]), np.array([1.0, 2.0]), np.zeros(2, bool), 0.9),
            "equal rewards: the better next state",
        ),
        (
            (np.array([0.3, 0.0]), np.array([1.0, 1.2]), np.zeros(2, bool), 0.9),
            "the reward counts too: 0.3 + 0.9 * 1.0 > 0 + 0.9 * 1.2",
        ),
        (
            (np.array([-0.25, 0.0]), np.array([5.0, 1.0]), np.array([True, False]), 0.9),
            "action 0 collides (terminal): its next state's value must not count",
        ),
    ]
    cases = [Case(args, ref(*args), hint) for args, hint in hand]
    rng = np.random.default_rng(10)
    for _ in range(20):
        a = int(rng.integers(2, 82))
        args = (rng.normal(0, 0.1, a), rng.normal(size=a), rng.random(a) < 0.1, float(rng.uniform(0.8, 1)))
        cases.append(Case(args, ref(*args), "a random case"))
    return run_cases(fn, cases, _compare)
