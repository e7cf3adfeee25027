"""Self-check for notebook 14: what the robot sees of a recorded crowd."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from mibe_lab.exercises.checks import Case, close, run_cases
from mibe_lab.sim.replay import sense


def reference_nearest_in_range(robot_xy, positions, k: int, sensing_range: float) -> np.ndarray:
    """Indices of the ``k`` nearest present pedestrians within ``sensing_range``, nearest first."""
    positions = np.asarray(positions, float)
    robot = np.asarray(robot_xy, float)[None]
    seen = sense(robot, positions[None], np.zeros_like(positions)[None], k, sensing_range)
    columns = seen.columns[0]
    return columns[columns >= 0]


def check_nearest_in_range(fn: Callable) -> bool:
    """Check ``fn(robot_xy (2,), positions (P, 2), k, sensing_range) -> indices`` (``replay.sense``).

    ``positions`` holds NaN rows for pedestrians not on the scene; the answer lists at most ``k``
    indices, nearest first, of pedestrians whose centre is within ``sensing_range`` (inclusive).
    """
    nan = np.nan
    hand = [
        (((0, 0), np.array([[3.0, 0], [1, 0], [2, 0]]), 2, 10.0), "the two nearest, nearest first: [1, 2]"),
        (((0, 0), np.array([[1.0, 0], [nan, nan], [0, 2]]), 3, 10.0), "a NaN row is nobody: skip it"),
        (((0, 0), np.array([[11.0, 0], [0, 4]]), 2, 10.0), "beyond the sensing range is not seen: [1]"),
        (((0, 0), np.array([[10.0, 0]]), 1, 10.0), "exactly at the range is seen (<=)"),
        (((1, 1), np.array([[1.0, 2], [2, 1], [0, 1]]), 2, 5.0), "a tie keeps the lower index first: [0, 1]"),
    ]
    cases = [Case(args, reference_nearest_in_range(*args), hint) for args, hint in hand]
    rng = np.random.default_rng(14)
    for _ in range(15):
        people = rng.uniform(-12, 12, (int(rng.integers(1, 30)), 2))
        people[rng.random(len(people)) < 0.2] = nan
        args = (tuple(rng.uniform(-2, 2, 2)), people, int(rng.integers(1, 11)), 10.0)
        cases.append(Case(args, reference_nearest_in_range(*args), "a random crowd"))
    return run_cases(fn, cases, lambda got, want: close(np.asarray(got, dtype=float).ravel(), want))
