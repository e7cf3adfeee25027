"""Self-check for notebook 04: one human's angular pedestrian grid, eq. 5-6 (``angular_grid``)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from mibe_lab.exercises.checks import Case, run_cases
from mibe_lab.inductive_bias.angular_grid import angular_grid


def reference_grid(offsets: np.ndarray, sectors: int, radius: float) -> np.ndarray:
    """``angular_grid`` of a human at the origin with neighbours at ``offsets (M, 2)`` (robot-centric)."""
    positions = np.vstack([np.zeros((1, 2)), np.asarray(offsets, float).reshape(-1, 2)])[None]
    return angular_grid(positions, sectors=sectors, radius=radius)[0, 0]


def check_angular_grid(fn: Callable) -> bool:
    """Check ``fn(offsets (M, 2), sectors, radius) -> (sectors,)``: the APG of one human.

    ``offsets`` are the other humans' positions minus this human's (robot-centric, m). Sector ``u``
    holds the angles ``[2 pi u / U, 2 pi (u + 1) / U)``, counter-clockwise from the +x axis; each
    entry is the nearest neighbour's distance in that sector, capped at ``radius``.
    """
    ref = reference_grid
    cases = [
        Case(
            (np.array([[1.0, 0.0]]), 4, 3.0),
            ref(np.array([[1.0, 0.0]]), 4, 3.0),
            "one neighbour on +x: [1, 3, 3, 3]",
        ),
        Case(
            (np.array([[0.0, -2.0]]), 4, 3.0),
            ref(np.array([[0.0, -2.0]]), 4, 3.0),
            "straight below is 270 deg, sector 3: wrap arctan2's negative angles into [0, 2 pi)",
        ),
        Case(
            (np.array([[0.0, 1.5]]), 4, 3.0),
            ref(np.array([[0.0, 1.5]]), 4, 3.0),
            "exactly 90 deg starts sector 1 (sectors are half-open)",
        ),
        Case(
            (np.array([[5.0, 0.0]]), 4, 3.0),
            ref(np.array([[5.0, 0.0]]), 4, 3.0),
            "farther than d_huma: capped at 3",
        ),
        Case(
            (np.array([[1.0, 0.1], [2.0, 0.2]]), 4, 3.0),
            ref(np.array([[1.0, 0.1], [2.0, 0.2]]), 4, 3.0),
            "two in one sector: the nearer one counts",
        ),
    ]
    rng = np.random.default_rng(4)
    for _ in range(20):
        offsets, sectors = rng.uniform(-4, 4, (int(rng.integers(1, 9)), 2)), int(rng.integers(1, 25))
        radius = float(rng.uniform(1, 5))
        cases.append(Case((offsets, sectors, radius), ref(offsets, sectors, radius), "a random case"))
    return run_cases(fn, cases)
