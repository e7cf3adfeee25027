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

from mibe_lab.config import EnvConfig


class PlacementError(ValueError):
    """The crowd cannot be placed without overlap within the allowed number of tries."""


def _clear(point: np.ndarray, others: np.ndarray, min_dist: np.ndarray) -> bool:
    """True when ``point`` keeps at least ``min_dist[k]`` from every ``others[k]``."""
    delta = others - point
    return bool(((delta * delta).sum(1) >= min_dist * min_dist).all())


def sample_humans(config: EnvConfig, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Sample start positions and goals of one episode's humans.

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
    min_dist[1:n + 1] = min_dist[n + 2:] = 2 * r + gap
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
            raise PlacementError(
                f"could not place human {index} of {config.num_humans} in scenario "
                f"{config.scenario!r} after placement_max_tries={config.placement_max_tries}; "
                "use fewer humans, a smaller radius or a larger circle/square")
        points[index + 1], points[n + 2 + index] = start, goal
    return points[1:n + 1].copy(), points[n + 2:].copy()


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
