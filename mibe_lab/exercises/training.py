"""Self-check for notebook 09: the double-DQN target of ``train.losses.td_loss``."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from mibe_lab.exercises.checks import Case, run_cases


def reference_double_dqn_target(
    reward, q_online_next, q_target_next, terminal, gamma_bar: float
) -> np.ndarray:
    """``r + gamma_bar * (1 - terminal) * Q_target(s', argmax_a' Q_online(s', a'))``, ``(B,)``."""
    q_online_next, q_target_next = np.asarray(q_online_next, float), np.asarray(q_target_next, float)
    best = q_online_next.argmax(-1)
    q_next = np.take_along_axis(q_target_next, best[:, None], -1)[:, 0]
    return np.asarray(reward, float) + gamma_bar * (1.0 - np.asarray(terminal, float)) * q_next


def check_double_dqn_target(fn: Callable) -> bool:
    """Check ``fn(reward, q_online_next, q_target_next, terminal, gamma_bar) -> (B,)`` targets.

    ``reward`` and ``terminal`` are ``(B,)``, the Q values of the next states ``(B, A)``.
    """
    ref = reference_double_dqn_target
    online, target = np.array([[1.0, 3.0, 2.0]]), np.array([[5.0, 0.5, 1.0]])
    hand = [
        (
            (np.array([0.1]), online, target, np.array([False]), 0.9),
            "the online net picks action 1 and the target net values it: 0.1 + 0.9 * 0.5; the plain "
            "max of the target net (5.0) is what double DQN avoids",
        ),
        (
            (np.array([-0.25]), online, target, np.array([True]), 0.9),
            "a terminal step has no future: r alone",
        ),
    ]
    cases = [Case(args, ref(*args), hint) for args, hint in hand]
    rng = np.random.default_rng(9)
    for _ in range(15):
        b, a = int(rng.integers(1, 9)), int(rng.integers(2, 82))
        args = (
            rng.normal(0, 0.1, b),
            rng.normal(size=(b, a)),
            rng.normal(size=(b, a)),
            rng.random(b) < 0.2,
            float(rng.uniform(0.8, 1)),
        )
        cases.append(Case(args, ref(*args), "a random case"))
    return run_cases(fn, cases)
