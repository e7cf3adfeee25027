"""Self-check for notebook 02: one human's repulsive force, eq. 15 (``apf.repulsive_force``)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from mibe_lab.exercises.checks import Case, run_cases
from mibe_lab.inductive_bias.apf import repulsive_force


def reference_repulsive_force(p_robot, p_human, radius_sum: float, phi: float, d_huma: float) -> np.ndarray:
    """``apf.repulsive_force`` (surface reading): a robot of radius ``radius_sum``, a point human."""
    robot = np.array([[*p_robot, 0.0, 0.0, radius_sum, 0.0, 4.0, 1.0, 0.0]], float)
    humans = np.array([[[*p_human, 0.0, 0.0, 0.0]]], float)
    return repulsive_force(robot, humans, phi=phi, d_huma=d_huma, distance="surface")[0, 0]


def check_repulsive_force(fn: Callable) -> bool:
    """Check ``fn(p_robot (2,), p_human (2,), radius_sum, phi, d_huma) -> (2,)``, eq. 15.

    ``d_i`` is the surface distance ``|p_robot - p_human| - radius_sum``; the force pushes the robot
    straight away from the human while ``d_i <= d_huma``, and is 0 beyond.
    """
    ref = reference_repulsive_force
    cases = [
        Case(
            ((0, 0), (1.6, 0), 0.6, 1.0, 3.0),
            ref((0, 0), (1.6, 0), 0.6, 1.0, 3.0),
            "d = 1.6 - 0.6 = 1 m: (1/1 - 1/3) / 1^2 = 0.667, pointing from the human to the robot (-x)",
        ),
        Case(
            ((0, 0), (0, 4.0), 0.6, 1.0, 3.0),
            ref((0, 0), (0, 4.0), 0.6, 1.0, 3.0),
            "d = 3.4 m > d_huma = 3 m: no force at all",
        ),
        Case(
            ((1, 1), (1, 1.8), 0.6, 2.0, 3.0),
            ref((1, 1), (1, 1.8), 0.6, 2.0, 3.0),
            "d = 0.2 m: phi (1/0.2 - 1/3) / 0.2^2, straight down; d is the surface distance, not centres'",
        ),
    ]
    rng = np.random.default_rng(2)
    while len(cases) < 25:
        p_robot, p_human = rng.uniform(-4, 4, 2), rng.uniform(-4, 4, 2)
        radius_sum, phi, d_huma = rng.uniform(0.3, 0.8), rng.uniform(0.1, 3), rng.uniform(0.5, 4)
        if np.linalg.norm(p_robot - p_human) - radius_sum < 0.05:
            continue
        args = (tuple(p_robot), tuple(p_human), radius_sum, phi, d_huma)
        cases.append(Case(args, ref(*args), "a random case"))
    return run_cases(fn, cases)
