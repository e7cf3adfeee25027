"""Self-check for notebook 01: is a velocity permitted by every ORCA half-plane?"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from mibe_lab.exercises.checks import Case, run_cases
from mibe_lab.viz.orca_plot import orca_decision


def reference_permitted(directions: np.ndarray, points: np.ndarray, velocity: np.ndarray) -> bool:
    """True when ``det(d_j, v - point_j) >= 0`` for every line ``j`` (the left side is permitted)."""
    off = np.asarray(velocity, float) - np.asarray(points, float)
    d = np.asarray(directions, float)
    return bool(np.all(d[:, 0] * off[:, 1] - d[:, 1] * off[:, 0] >= -1e-6))


def _compare(got, expected) -> str | None:
    if not isinstance(got, (bool, np.bool_)):
        return f"returned {got!r}; expected a bool"
    return None if bool(got) == expected else f"returned {bool(got)}; expected {expected}"


def check_permitted(fn: Callable) -> bool:
    """Check ``fn(directions (L, 2), points (L, 2), velocity (2,)) -> bool``.

    A velocity on a line (``det`` down to -1e-6: ORCA works in float32) is permitted. The cases are
    the lines ``orca_half_planes`` builds for random crowds: ORCA's own new velocity
    (permitted whenever its linear program is feasible) and velocities pushed across a line.
    """
    east = np.array([[1.0, 0.0]])
    origin = np.zeros((1, 2))
    cases = [
        Case((east, origin, np.array([0.0, 0.5])), True, "direction +x: the permitted side is left, +y"),
        Case((east, origin, np.array([0.0, -0.5])), False, "below a line pointing +x is forbidden"),
        Case((east, origin, np.array([0.7, 0.0])), True, "on the line counts as permitted (>= 0)"),
        Case(
            (np.array([[1.0, 0.0], [0.0, 1.0]]), np.array([[0.0, -1.0], [1.0, 0.0]]), np.array([2.0, 0.0])),
            False,
            "every line must hold: right of the second line (direction +y through (1, 0))",
        ),
    ]
    rng = np.random.default_rng(1)
    while len(cases) < 30:
        positions = rng.uniform(-3, 3, (5, 2))
        velocities = rng.uniform(-1, 1, (5, 2))
        decision = orca_decision(positions, velocities, np.full(5, 0.3), 0, rng.uniform(-1, 1, 2), 1.0)
        if not decision["feasible"] or len(decision["points"]) == 0:
            continue
        d, p, new = decision["directions"], decision["points"], decision["new_velocity"]
        cases.append(
            Case((d, p, new), reference_permitted(d, p, new), "ORCA's own answer satisfies every half-plane")
        )
        normal = np.array([d[0, 1], -d[0, 0]])  # points to the forbidden side of line 0
        pushed = new + (0.5 + (normal @ (new - p[0]))) * normal
        cases.append(Case((d, p, pushed), reference_permitted(d, p, pushed), "pushed across line 0"))
    return run_cases(fn, cases, _compare)
