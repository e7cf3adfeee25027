"""The safety shield's geometry and choice rule, as pure functions of arrays (``policies.shield``).

``predict_humans`` (the crowd over the horizon), ``sweep_clearance`` (each candidate's smallest
clearance to each human), ``choose`` (the two tests, then the ``widest`` fallback),
``clear_steps`` and ``latest_choice`` (the ``latest`` fallback) and ``choice_margin`` (how near the
choice came to another). ``mibe_lab.policies.shield`` gives the steps in words and wraps a policy
with them (``Shielded``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from mibe_lab.sim.events import closest_approach

TIERS = ("discomfort", "contact", "fallback")
"""What picked the action, ``last_tier`` 1, 2 and 3."""
TOLERANCE = 1e-9
"""m; a robot that holds its distance exactly must not fail the test on rounding."""


def predict_humans(
    humans: np.ndarray, steps: int, dt: float, predictor: Any = None, mask: np.ndarray | None = None
) -> np.ndarray:
    """Predicted human positions at the knots of the sweep.

    Args:
        humans: ``(B, N, 5)`` world human states.
        steps: horizon in time steps.
        dt: time step, s.
        predictor: None for constant velocity, or a state predictor ``(B, N, 5) -> (B, N, 5)``
            (``mibe_lab.nets.state_predictor``, torch), rolled out ``steps`` times.
        mask: ``(B, N)`` bool, the humans present (None: all), passed to the predictor.

    Returns:
        ``(B, S + 1, N, 2)`` positions, m, at ``S + 1`` evenly spaced times from now to the horizon:
        ``S = 1`` (one straight segment) for constant velocity, ``S = steps`` for a predictor.
    """
    if predictor is None:
        start = humans[..., :2]
        return np.stack([start, start + humans[..., 2:4] * (steps * dt)], 1)
    h = torch.as_tensor(humans, dtype=torch.float32)
    m = None if mask is None else torch.as_tensor(mask, dtype=torch.bool)
    knots = [h[..., :2]]
    with torch.no_grad():
        for _ in range(steps):
            h = predictor(h, m)
            knots.append(h[..., :2])
    return torch.stack(knots, 1).double().numpy()


def sweep_clearance(
    robot: np.ndarray,
    velocities: np.ndarray,
    human_knots: np.ndarray,
    human_radius: np.ndarray,
    horizon: float,
) -> np.ndarray:
    """Smallest surface distance between the robot disc, held at each velocity, and each human.

    Args:
        robot: ``(B, 9)`` world robot states (position and radius are used).
        velocities: ``(B, K, 2)`` candidate velocities, m/s, each held for the whole horizon.
        human_knots: ``(B, S + 1, N, 2)`` human positions at ``S + 1`` evenly spaced times from now
            to ``horizon`` (``predict_humans``); humans move linearly between knots.
        human_radius: ``(B, N)`` human radii, m.
        horizon: length of the sweep, s.

    Returns:
        ``(B, K, N)`` clearance, m: negative means the discs overlap at some time in the sweep.
    """
    b, k = velocities.shape[:2]
    segments, n = human_knots.shape[1] - 1, human_knots.shape[2]
    step = horizon / segments
    start = robot[:, None, :2]
    centre = np.full((b, k, n), np.inf)
    for s in range(segments):
        r0 = (start + velocities * (s * step)).reshape(b * k, 2)
        r1 = (start + velocities * ((s + 1) * step)).reshape(b * k, 2)
        h0, h1 = (np.repeat(human_knots[:, j], k, 0) for j in (s, s + 1))
        centre = np.minimum(centre, closest_approach(r0, r1, h0, h1).reshape(b, k, n))
    return centre - robot[:, None, None, 4] - human_radius[:, None, :]


def choose(
    clearance: np.ndarray, current: np.ndarray, ranking: np.ndarray, distances: tuple[float, ...]
) -> tuple[np.ndarray, np.ndarray]:
    """The shield's choice among candidates (steps 4 and 5 of the module docstring).

    Args:
        clearance: ``(B, K, N)`` swept clearance of every candidate to every human, m.
        current: ``(B, N)`` clearance now, m.
        ranking: ``(B, K)`` the policy's preference, larger is better (``inf`` for its own pick).
        distances: the tests in order, m (``(d_safe + margin, margin)``).

    Returns:
        ``(choice (B,), tier (B,))``: candidate index, and 1-based index of the test that picked
        it (``len(distances) + 1`` where every candidate failed and the widest sweep won).
    """
    b = clearance.shape[0]
    clearance = np.where(np.isnan(clearance), -np.inf, clearance)  # a NaN velocity never passes
    big = np.finfo(float).max
    ranking = np.nan_to_num(ranking, nan=-big, posinf=big, neginf=-big)
    choice, tier = np.zeros(b, dtype=np.int64), np.zeros(b, dtype=np.int64)
    open_rows = np.ones(b, dtype=bool)
    for t, distance in enumerate(distances, 1):
        need = np.minimum(distance, current)[:, None, :] - TOLERANCE
        passes = (clearance >= need).all(-1) & open_rows[:, None]
        found = passes.any(-1)
        choice[found] = np.where(passes, ranking, -np.inf)[found].argmax(-1)
        tier[found] = t
        open_rows &= ~found
    if open_rows.any():
        worst = clearance[open_rows].min(-1)  # (R, K)
        widest = worst >= worst.max(-1, keepdims=True) - TOLERANCE
        choice[open_rows] = np.where(widest, ranking[open_rows], -np.inf).argmax(-1)
        tier[open_rows] = len(distances) + 1
    return choice, tier


def clear_steps(
    robot: np.ndarray,
    candidates: np.ndarray,
    humans: np.ndarray,
    current: np.ndarray,
    margin: float,
    dt: float,
    knots: np.ndarray,
    mask: np.ndarray | None = None,
) -> np.ndarray:
    """``(B, K)`` steps of the horizon over which each candidate passes the contact test.

    Args:
        robot: ``(B, 9)`` world robot states.
        candidates: ``(B, K, 2)`` candidate velocities, m/s, each held for the whole horizon.
        humans: ``(B, N, 5)`` world human states (the radius is used).
        current: ``(B, N)`` clearance now, m.
        margin: the contact test's distance, m.
        dt: time step, s.
        knots: ``(B, H + 1, N, 2)`` predicted human positions at every step of the horizon.
        mask: ``(B, N)`` humans present (None: all); the others constrain nothing.

    Returns:
        For each candidate the largest ``j <= H`` such that its sweep over the first ``j`` steps
        keeps every human at ``min(margin, c_i(0))`` or more (0: it fails in the first step).
    """
    need = np.minimum(margin, current)[:, None, :] - TOLERANCE
    clear = np.ones(candidates.shape[:2], dtype=bool)
    steps = np.zeros(candidates.shape[:2], dtype=np.int64)
    for j in range(1, knots.shape[1]):
        sweep = sweep_clearance(robot, candidates, knots[:, : j + 1], humans[..., 4], j * dt)
        if mask is not None:
            sweep = np.where(mask[:, None, :], sweep, np.inf)
        clear &= (np.where(np.isnan(sweep), -np.inf, sweep) >= need).all(-1)
        steps += clear
    return steps


def latest_choice(clearance: np.ndarray, ranking: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """``(B,)`` the ``latest`` fallback: most ``steps`` clear, then the widest, then the best ranked.

    ``clearance`` ``(B, K, N)`` over the whole horizon, ``ranking`` ``(B, K)`` as in ``choose``,
    ``steps`` ``(B, K)`` from ``clear_steps``.
    """
    clearance = np.where(np.isnan(clearance), -np.inf, clearance)
    big = np.finfo(float).max
    ranking = np.nan_to_num(ranking, nan=-big, posinf=big, neginf=-big)
    latest = steps == steps.max(-1, keepdims=True)
    worst = np.where(latest, clearance.min(-1), -np.inf)
    widest = latest & (worst >= worst.max(-1, keepdims=True) - TOLERANCE)
    return np.where(widest, ranking, -np.inf).argmax(-1)


def choice_margin(
    clearance: np.ndarray,
    current: np.ndarray,
    ranking: np.ndarray,
    distances: tuple[float, ...],
    choice: np.ndarray,
    tier: np.ndarray,
) -> np.ndarray:
    """``(B,)`` how near ``choose`` came to another candidate.

    The chosen candidate's ranking minus the best other one that passed the same test (inf where
    nothing else passed, or where the policy's own velocity passed: its ranking is not compared).
    The tests themselves compare float64 clearances, the same on every CPU; the ranking is the
    policy's (torch) values.
    """
    clearance = np.where(np.isnan(clearance), -np.inf, clearance)
    big = np.finfo(float).max
    ranking = np.nan_to_num(ranking, nan=-big, posinf=big, neginf=-big)
    eligible = np.zeros(ranking.shape, dtype=bool)
    for t, distance in enumerate(distances, 1):
        rows = tier == t
        need = np.minimum(distance, current[rows])[:, None, :] - TOLERANCE
        eligible[rows] = (clearance[rows] >= need).all(-1)
    rows = tier == len(distances) + 1
    if rows.any():
        worst = clearance[rows].min(-1)
        eligible[rows] = worst >= worst.max(-1, keepdims=True) - TOLERANCE
    b = np.arange(len(choice))
    eligible[b, choice] = False
    chosen = ranking[b, choice]
    runner_up = np.where(eligible, ranking, -np.inf).max(-1)
    with np.errstate(over="ignore"):  # ranks of +-big (no ranking of their own) are far apart
        margin = np.where(np.isfinite(runner_up), chosen - runner_up, np.inf)
    return np.where(choice == 0, np.inf, margin)
