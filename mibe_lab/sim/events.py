"""What happened during one step: collision, success, timeout, discomfort, separations.

A pure function of the state before and after a step, so the simulator and every planner (which rolls
predicted states forward) detect events, and hence rewards, identically. NumPy or torch in, same out.

Collision is judged by the closest approach *during* the step, not only at its end (CrowdNav): robot
and human both move in straight lines over the step, so the relative position is
``p(s) = p0 + s * (p1 - p0)`` for ``s`` in ``[0, 1]`` and its minimum norm has a closed form.
"""

from __future__ import annotations

from typing import Any, NamedTuple

from mibe_lab.state import array_module, check_state


class StepEvents(NamedTuple):
    """Per-episode outcome of one step; every field has leading shape ``(B,)``."""

    collision: Any
    """Robot touched a human during the step (bool)."""
    success: Any
    """Robot ended the step within its radius of the goal, without collision (bool)."""
    timeout: Any
    """Time ran out without collision or success (bool)."""
    discomfort: Any
    """Some human came closer than ``d_safe`` (surface to surface) but no collision (bool)."""
    separation: Any
    """``(B, N)`` closest surface-to-surface distance to each human during the step, m."""
    min_separation: Any
    """``(B,)`` minimum of ``separation`` over humans (``inf`` when there are none), m."""
    goal_distance: Any
    """``(B,)`` robot-to-goal centre distance after the step, m."""

    @property
    def done(self) -> Any:
        """Episode ended (collision, success or timeout)."""
        return self.collision | self.success | self.timeout


def closest_approach(robot_start: Any, robot_end: Any, human_start: Any, human_end: Any) -> Any:
    """Minimum centre distance between robot and each human while both move linearly.

    Args:
        robot_start: ``(B, 2)`` robot positions at the start of the step.
        robot_end: ``(B, 2)`` robot positions at the end of the step.
        human_start: ``(B, N, 2)`` human positions at the start of the step.
        human_end: ``(B, N, 2)`` human positions at the end of the step.

    Returns:
        ``(B, N)`` smallest centre-to-centre distance over the step, m.
    """
    xp = array_module(robot_start)
    p0 = human_start - robot_start[:, None, :]
    p1 = human_end - robot_end[:, None, :]
    e = p1 - p0
    ee = (e * e).sum(-1)
    pe = (p0 * e).sum(-1)
    # s* = -p0.e / |e|^2 clipped to the step; a zero relative displacement keeps s = 0.
    safe_ee = xp.where(ee > 0, ee, xp.ones_like(ee))
    s = xp.where(ee > 0, -pe / safe_ee, xp.zeros_like(ee))
    s = s.clip(0.0, 1.0)
    closest = p0 + s[..., None] * e
    return xp.sqrt((closest * closest).sum(-1))


def step_events(
    robot: Any,
    humans: Any,
    next_robot: Any,
    next_humans: Any,
    *,
    d_safe: float = 0.2,
    timed_out: Any = None,
    mask: Any = None,
) -> StepEvents:
    """Detect the events of one step from the states before and after it.

    Args:
        robot: ``(B, 9)`` robot states before the step.
        humans: ``(B, N, 5)`` human states before the step.
        next_robot: ``(B, 9)`` robot states after the step.
        next_humans: ``(B, N, 5)`` human states after the step.
        d_safe: discomfort distance, m (paper: 0.2).
        timed_out: ``(B,)`` bool, time limit reached after this step (None = never).
        mask: ``(B, N)`` bool, True for present humans (None = all present).

    Returns:
        ``StepEvents``; collision takes precedence over success, success over timeout.
    """
    check_state(robot, humans)
    xp = array_module(robot)
    centre = closest_approach(robot[:, :2], next_robot[:, :2], humans[..., :2], next_humans[..., :2])
    separation = centre - humans[..., 4] - robot[:, None, 4]
    if mask is not None:
        separation = xp.where(mask, separation, xp.full_like(separation, float("inf")))
    if separation.shape[-1] == 0:
        min_sep = xp.full_like(robot[:, 0], float("inf"))
    else:
        min_sep = xp.amin(separation, -1)
    goal_distance = xp.sqrt(((next_robot[:, 5:7] - next_robot[:, :2]) ** 2).sum(-1))
    collision = min_sep < 0
    success = (goal_distance < next_robot[:, 4]) & ~collision
    if timed_out is None:
        timeout = xp.zeros_like(collision)
    else:
        timeout = timed_out & ~collision & ~success
    discomfort = (min_sep < d_safe) & ~collision
    return StepEvents(collision, success, timeout, discomfort, separation, min_sep, goal_distance)
