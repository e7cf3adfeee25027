"""Self-checks for the exercises of notebook 13 (the safety shield).

Each ``check_*`` takes the student's function, runs it on hand-built cases whose answers are known
and on random cases against ``mibe_lab.policies.shield``, prints what is wrong (or that every check
passed) and returns True only when all pass. A stub that still raises ``NotImplementedError`` is
reported as such, so a notebook can run top to bottom before the exercise is done.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from mibe_lab.policies.shield import choose, sweep_clearance


def reference_swept_clearance(p_robot, v_robot, p_human, v_human, radius_sum: float, horizon: float) -> float:
    """``min over t in [0, T] of |p_h - p_r + (v_h - v_r) t| - (r_r + r_h)``, m (one pair)."""
    robot = np.array([[*p_robot, 0.0, 0.0, radius_sum, 0.0, 0.0, 1.0, 0.0]], dtype=float)
    knots = np.array([[[p_human], [np.add(p_human, np.multiply(v_human, horizon))]]], dtype=float)
    velocity = np.array([[v_robot]], dtype=float)
    return float(sweep_clearance(robot, velocity, knots, np.zeros((1, 1)), horizon)[0, 0, 0])


def _call(fn: Callable, *args) -> tuple[object, str | None]:
    try:
        return fn(*args), None
    except NotImplementedError:
        return None, "not implemented yet: replace the `raise NotImplementedError` with your code"
    except Exception as error:  # report, do not crash the notebook
        return None, f"raised {type(error).__name__}: {error}"


def check_swept_clearance(fn: Callable) -> bool:
    """Check ``fn(p_robot, v_robot, p_human, v_human, radius_sum, horizon) -> float`` (Exercise 1).

    ``p_*`` and ``v_*`` are ``(2,)`` positions (m) and velocities (m/s), held for ``horizon`` s.
    """
    cases = [  # (arguments, what a wrong answer usually means)
        (
            ((0, 0), (1, 0), (2, 0), (0, 0), 0.6, 3.0),
            "head-on: the robot walks through the human at t = 2 s, so -0.6 (surface distance, m)",
        ),
        (
            ((0, 0), (0, 0), (1, 0), (1, 0), 0.6, 2.0),
            "a receding human is closest now (t = 0): clip t at 0 from below",
        ),
        (
            ((0, 0), (0, 0), (5, 0), (-1, 0), 0.6, 1.0),
            "the closest approach after the horizon does not count: clip t at the horizon",
        ),
        (((0, 0), (1, 0), (2, 0), (0, 0), 0.6, 1.0), "head-on, 1 s: centres 1 m apart at the end, 0.4"),
        (
            ((0, 0), (0.5, 0.5), (1, 1), (0.5, 0.5), 0.6, 1.0),
            "equal velocities: the distance never changes (do not divide by |dv|^2 = 0)",
        ),
    ]
    rng = np.random.default_rng(0)
    for _ in range(20):
        args = (
            tuple(rng.uniform(-3, 3, 2)),
            tuple(rng.uniform(-1, 1, 2)),
            tuple(rng.uniform(-3, 3, 2)),
            tuple(rng.uniform(-1, 1, 2)),
            float(rng.uniform(0.3, 0.8)),
            float(rng.uniform(0.25, 3)),
        )
        cases.append((args, "a random case"))
    for args, hint in cases:
        got, error = _call(fn, *args)
        if error:
            print(error)
            return False
        expected = reference_swept_clearance(*args)
        try:
            value = float(got)
        except (TypeError, ValueError):
            print(f"fn{args} returned {got!r}; expected a number (m)")
            return False
        if not math.isfinite(value) or abs(value - expected) > 1e-6:
            extra = ""
            if math.isfinite(value) and abs(value - expected - args[4]) < 1e-6:
                extra = " (you returned the centre distance: subtract radius_sum)"
            print(f"fn{args} = {value:.4f}, expected {expected:.4f}: {hint}{extra}")
            return False
    print(f"all {len(cases)} checks passed")
    return True


def check_shield_choice(fn: Callable) -> bool:
    """Check ``fn(clearance (K, N), current (N,), ranking (K,), distances) -> int`` (Exercise 2).

    The answer must be the candidate index that ``mibe_lab.policies.shield.choose`` picks.
    """
    d = (0.2, 0.0)
    cases = [
        (
            np.array([[0.5], [0.5], [0.5]]),
            np.array([1.0]),
            np.array([np.inf, 2.0, 1.0]),
            "the policy's own velocity (index 0, rank inf) passes: keep it",
        ),
        (
            np.array([[0.1], [0.25], [0.3]]),
            np.array([1.0]),
            np.array([np.inf, 2.0, 1.0]),
            "0 fails the discomfort test; of 1 and 2 (both pass) take the better ranked",
        ),
        (
            np.array([[0.1], [-0.1], [0.05]]),
            np.array([1.0]),
            np.array([np.inf, 2.0, 1.0]),
            "none passes 0.2 m; the contact test (0 m) is passed by 0 and 2: take the better ranked",
        ),
        (
            np.array([[-0.3], [-0.1], [-0.2]]),
            np.array([1.0]),
            np.array([np.inf, 1.0, 2.0]),
            "every sweep touches: take the one with the largest clearance",
        ),
        (
            np.array([[0.09], [0.1], [0.3]]),
            np.array([0.1]),
            np.array([np.inf, 2.0, 1.0]),
            "already 0.1 m away (inside 0.2): holding the gap passes, so compare with min(m, current)",
        ),
    ]
    rng = np.random.default_rng(1)
    for _ in range(30):
        k, n = int(rng.integers(2, 8)), int(rng.integers(1, 4))
        current = rng.uniform(-0.05, 1.0, n)
        clearance = np.minimum(current, rng.uniform(-0.4, 0.8, (k, n)))
        ranking = np.concatenate([[np.inf], rng.permutation(k - 1).astype(float)])
        cases.append((clearance, current, ranking, "a random case"))
    for clearance, current, ranking, hint in cases:
        got, error = _call(fn, clearance, current, ranking, d)
        if error:
            print(error)
            return False
        expected = int(choose(clearance[None], current[None], ranking[None], d)[0][0])
        if not isinstance(got, (int, np.integer)) or int(got) != expected:
            print(
                f"clearance\n{np.round(clearance, 3)}\ncurrent {np.round(current, 3)}, ranking {ranking}: "
                f"got {got!r}, expected {expected}: {hint}"
            )
            return False
    print(f"all {len(cases)} checks passed")
    return True
