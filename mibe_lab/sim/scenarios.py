"""Where humans start and where they go: circle crossing, square crossing, new goals.

Generation follows CrowdNav's rules so methods meet comparable crowds:

* circle crossing: a uniform angle on the ``circle_radius`` circle plus uniform noise in
  ``[-circle_noise, circle_noise]`` per coordinate; the goal is the antipode of the start.
* square crossing: start in one half of the square (random side), goal in the other half.
* a candidate is rejected while its start or goal is closer than ``r_i + r_j + placement_gap`` to
  another agent's start or goal (the robot's start and goal included, as in CrowdNav).

Every episode draws from its own ``numpy.random.Generator`` seeded by the episode's seed, so a crowd
depends only on its seed, never on the batch it was simulated in.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from mibe_lab.config import EnvConfig


class PlacementError(ValueError):
    """The crowd cannot be placed without overlap within the allowed number of tries."""


def _clear(point: np.ndarray, others: np.ndarray, min_dist: np.ndarray) -> bool:
    """True when ``point`` keeps at least ``min_dist[k]`` from every ``others[k]``."""
    delta = others - point
    return bool(((delta * delta).sum(1) >= min_dist * min_dist).all())


def sample_humans(config: EnvConfig, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Sample start positions and goals of one episode's humans (compiled; see the reference).

    Draws exactly what ``sample_humans_reference`` draws, in the same order from the same
    generator, so the crowds and the generator's state afterwards are identical; only the Python
    overhead of the rejection loop is gone (a reset costs microseconds, not a millisecond).
    Arguments, result and ``PlacementError`` as ``sample_humans_reference``.
    """
    starts, goals, failed = _place(
        rng,
        config.num_humans,
        config.num_circle_humans,
        config.human_radius,
        config.robot_radius,
        config.placement_gap,
        config.square_width,
        config.circle_radius,
        config.circle_noise,
        config.placement_max_tries,
        float(config.robot_start[0]),
        float(config.robot_start[1]),
        float(config.robot_goal[0]),
        float(config.robot_goal[1]),
    )
    if failed >= 0:
        raise _placement_error(config, failed)
    return starts, goals


def _placement_error(config: EnvConfig, index: int) -> PlacementError:
    return PlacementError(
        f"could not place human {index} of {config.num_humans} in scenario {config.scenario!r} "
        f"after placement_max_tries={config.placement_max_tries}; use fewer humans, a smaller "
        "radius or a larger circle/square"
    )


@njit(cache=True)
def _place(
    rng, n, num_circle, r, robot_radius, gap, width, circle_radius, circle_noise, max_tries, sx, sy, gx, gy
):
    """The rejection loop of ``sample_humans_reference``, operation for operation.

    Returns ``(starts, goals, failed)``: ``failed`` is the index of the human that could not be
    placed, or -1.
    """
    points = np.empty((2 * (n + 1), 2))
    min_dist = np.empty(2 * (n + 1))
    points[0, 0], points[0, 1], points[n + 1, 0], points[n + 1, 1] = sx, sy, gx, gy
    min_dist[0] = min_dist[n + 1] = r + robot_radius + gap
    min_dist[1 : n + 1] = 2 * r + gap
    min_dist[n + 2 :] = 2 * r + gap
    start, goal = np.empty(2), np.empty(2)
    for index in range(n):
        circle = index < num_circle
        placed = 0
        for _ in range(max_tries):
            if circle:
                angle = rng.uniform(0.0, 2.0 * np.pi)
                noise = rng.uniform(-circle_noise, circle_noise, size=2)
                start[0] = circle_radius * np.cos(angle) + noise[0]
                start[1] = circle_radius * np.sin(angle) + noise[1]
                goal[0], goal[1] = -start[0], -start[1]
            else:
                side = 1.0 if rng.random() < 0.5 else -1.0
                start[0] = rng.random() * width / 2 * side
                start[1] = (rng.random() - 0.5) * width
                goal[0] = -rng.random() * width / 2 * side
                goal[1] = (rng.random() - 0.5) * width
            if _clear_of(start, points, min_dist, index, n) and _clear_of(goal, points, min_dist, index, n):
                placed = 1
                break
        if not placed:
            return points[1 : n + 1].copy(), points[n + 2 :].copy(), index
        points[index + 1, 0], points[index + 1, 1] = start[0], start[1]
        points[n + 2 + index, 0], points[n + 2 + index, 1] = goal[0], goal[1]
    return points[1 : n + 1].copy(), points[n + 2 :].copy(), -1


@njit(cache=True)
def _clear_of(point, points, min_dist, index, n):
    """``_clear`` against the placed rows: starts ``0..index`` and goals ``n+1..n+1+index``."""
    for k in range(2 * (n + 1)):
        if index < k < n + 1 or k > n + 1 + index:
            continue
        dx, dy = points[k, 0] - point[0], points[k, 1] - point[1]
        if not dx * dx + dy * dy >= min_dist[k] * min_dist[k]:
            return False
    return True


def sample_humans_reference(config: EnvConfig, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """``sample_humans`` written in plain NumPy: the readable definition, and the tests' oracle.

    Args:
        config: the scene.
        rng: the episode's generator.

    Returns:
        ``(starts (N, 2), goals (N, 2))`` in m; the first ``num_circle_humans`` rows are circle
        crossers, the rest square crossers.

    Raises:
        PlacementError: if some human cannot be placed within ``placement_max_tries`` samples.
    """
    r, gap, width = config.human_radius, config.placement_gap, config.square_width
    n = config.num_humans
    # rows 0..n: starts (robot first), rows n+1..2n+1: goals; filled as humans are placed
    points = np.empty((2 * (n + 1), 2))
    min_dist = np.empty(2 * (n + 1))
    points[0], points[n + 1] = config.robot_start, config.robot_goal
    min_dist[[0, n + 1]] = r + config.robot_radius + gap
    min_dist[1 : n + 1] = min_dist[n + 2 :] = 2 * r + gap
    for index in range(n):
        circle = index < config.num_circle_humans
        placed = np.concatenate([np.arange(index + 1), np.arange(n + 1, n + 2 + index)])
        others, limits = points[placed], min_dist[placed]
        for _ in range(config.placement_max_tries):
            if circle:
                angle = rng.uniform(0.0, 2.0 * np.pi)
                noise = rng.uniform(-config.circle_noise, config.circle_noise, size=2)
                start = config.circle_radius * np.array([np.cos(angle), np.sin(angle)]) + noise
                goal = -start
            else:
                side = 1.0 if rng.random() < 0.5 else -1.0
                start = np.array([rng.random() * width / 2 * side, (rng.random() - 0.5) * width])
                goal = np.array([-rng.random() * width / 2 * side, (rng.random() - 0.5) * width])
            if _clear(start, others, limits) and _clear(goal, others, limits):
                break
        else:
            raise _placement_error(config, index)
        points[index + 1], points[n + 2 + index] = start, goal
    return points[1 : n + 1].copy(), points[n + 2 :].copy()


def sample_new_goal(config: EnvConfig, position: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A new goal uniform in the square, at least ``2 r + placement_gap`` from ``position``.

    The paper re-samples a reached human's goal anywhere in the square; the minimum distance only
    avoids a goal the human has already reached. Falls back to the mirrored position after the
    allowed tries (never loops forever).
    """
    half = config.square_width / 2
    min_dist = 2 * config.human_radius + config.placement_gap
    for _ in range(config.placement_max_tries):
        goal = rng.uniform(-half, half, size=2)
        if np.hypot(*(goal - position)) >= min_dist:
            return goal
    return -np.asarray(position, float)
