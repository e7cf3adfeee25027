"""Self-check for notebook 15: the share of a route a robot spends creeping."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from mibe_lab.behaviour import SLOW_SPEED, episode_behaviour
from mibe_lab.exercises.checks import Case, run_cases


def reference_slow_share(robot_path) -> float:
    """``behaviour``'s ``slow_fraction``: the share of steps slower than ``SLOW_SPEED`` m/s."""
    robot = np.asarray(robot_path, float)
    return episode_behaviour(robot, np.zeros((len(robot), 0, 5)), 0.25)["slow_fraction"]


def _path(speeds) -> np.ndarray:
    robot = np.zeros((len(speeds) + 1, 9))
    robot[:, 4], robot[:, 6] = 0.3, 8.0
    robot[1:, 3] = speeds  # the velocity of each step, along y
    robot[1:, 1] = np.cumsum(np.asarray(speeds) * 0.25)
    return robot


def check_slow_share(fn: Callable) -> bool:
    """Check ``fn(robot_path (T + 1, 9)) -> float``: the share of steps slower than 0.3 m/s."""
    ref = reference_slow_share
    hand = [
        ((_path([1.0, 1.0, 0.1, 0.1]),), f"two of four steps below {SLOW_SPEED} m/s: 0.5"),
        ((_path([SLOW_SPEED, 0.0]),), f"exactly {SLOW_SPEED} m/s is not slow (strictly below)"),
        ((_path([0.2, 0.2, 0.2]),), "the speed is the executed velocity of each step (robot_path[1:, 2:4])"),
    ]
    cases = [Case(args, ref(*args), hint) for args, hint in hand]
    rng = np.random.default_rng(15)
    for _ in range(15):
        speeds = rng.uniform(0, 1, int(rng.integers(1, 100)))
        cases.append(Case((_path(speeds),), ref(_path(speeds)), "a random route"))
    return run_cases(fn, cases)
