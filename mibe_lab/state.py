"""The state arrays and the one robot-centric transform every method uses.

World-frame state (float64 in the simulator):

* robot ``(B, 9)``: ``px, py, vx, vy, radius, gx, gy, v_pref, theta``  (eq. 1)
* humans ``(B, N, 5)``: ``px, py, vx, vy, radius``  (eq. 2)

Networks see CrowdNav's robot-centric frame: origin at the robot, x-axis pointing at the goal. The
functions here accept NumPy arrays or torch tensors and return the same kind, so the simulator, the
planners (which roll predicted states forward as tensors) and the notebooks share one definition.
"""

from __future__ import annotations

from typing import Any

import numpy as np

ROBOT_FIELDS = ("px", "py", "vx", "vy", "radius", "gx", "gy", "v_pref", "theta")
HUMAN_FIELDS = ("px", "py", "vx", "vy", "radius")
ROBOT_FEATURES = ("dg", "v_pref", "theta", "radius", "vx", "vy")
"""Robot features in the robot-centric frame (CrowdNav order)."""
HUMAN_FEATURES = ("px", "py", "vx", "vy", "radius", "da", "radius_sum")
"""Per-human features in the robot-centric frame (CrowdNav order)."""
ROBOT_DIM = len(ROBOT_FIELDS)
HUMAN_DIM = len(HUMAN_FIELDS)


def array_module(array: Any) -> Any:
    """The array module (numpy or torch) that owns ``array``.

    Every equation module is written once against this ``xp`` (``xp.sqrt``, ``xp.where`` ...), so the
    same code runs on NumPy arrays in the simulator and on torch tensors in training and planning.
    """
    if isinstance(array, (np.ndarray, np.generic, float, int)):
        return np
    import torch

    if isinstance(array, torch.Tensor):
        return torch
    raise TypeError(f"expected a numpy array or torch tensor, got {type(array).__name__}")


def check_state(robot: Any, humans: Any) -> None:
    """Raise ``ValueError`` unless ``robot`` is ``(B, 9)`` and ``humans`` is ``(B, N, 5)``."""
    if robot.ndim != 2 or robot.shape[-1] != ROBOT_DIM:
        raise ValueError(f"robot state has shape {tuple(robot.shape)}; expected (B, {ROBOT_DIM})")
    if humans.ndim != 3 or humans.shape[-1] != HUMAN_DIM:
        raise ValueError(f"human state has shape {tuple(humans.shape)}; expected (B, N, {HUMAN_DIM})")
    if humans.shape[0] != robot.shape[0]:
        raise ValueError(f"batch sizes differ: robot {robot.shape[0]}, humans {humans.shape[0]}")


def goal_heading(robot: Any) -> Any:
    """Angle of the robot-to-goal vector in the world frame, ``(B,)`` in rad."""
    xp = array_module(robot)
    return (
        xp.arctan2(robot[:, 6] - robot[:, 1], robot[:, 5] - robot[:, 0])
        if xp is np
        else xp.atan2(robot[:, 6] - robot[:, 1], robot[:, 5] - robot[:, 0])
    )


def heading_wrap_margin(robot: Any) -> Any:
    """``(...,)`` rad between the heading feature ``theta - goal angle`` and its wrap at +-pi.

    ``robot_centric`` wraps the heading into ``(-pi, pi]``: a robot facing straight away from its
    goal sits on that jump, and the last bit of a CPU's ``sin`` or ``atan2`` then decides whether the
    network sees +pi or -pi. A small value marks that near-tie (``tree_search.decision_margin``).
    """
    xp = array_module(robot)
    goal = (
        xp.arctan2(robot[..., 6] - robot[..., 1], robot[..., 5] - robot[..., 0])
        if xp is np
        else xp.atan2(robot[..., 6] - robot[..., 1], robot[..., 5] - robot[..., 0])
    )
    gap = xp.remainder(robot[..., 8] - goal, 2 * np.pi)  # [0, 2 pi): the wrap is at pi
    return xp.abs(gap - np.pi)


def rotate(x: Any, y: Any, cos: Any, sin: Any) -> tuple[Any, Any]:
    """Express world vectors ``(x, y)`` in a frame rotated by the angle with ``cos``/``sin``."""
    return x * cos + y * sin, y * cos - x * sin


def to_world(x: Any, y: Any, cos: Any, sin: Any) -> tuple[Any, Any]:
    """Inverse of ``rotate``: robot-frame vectors back to world axes."""
    return x * cos - y * sin, x * sin + y * cos


def robot_centric(robot: Any, humans: Any) -> tuple[Any, Any]:
    """Transform world states into CrowdNav's robot-centric features.

    Args:
        robot: ``(B, 9)`` world robot state.
        humans: ``(B, N, 5)`` world human states.

    Returns:
        ``(robot_features (B, 6), human_features (B, N, 7))`` in the frame centred on the robot with
        the x-axis towards the goal; see ``ROBOT_FEATURES`` and ``HUMAN_FEATURES``.
    """
    check_state(robot, humans)
    xp = array_module(robot)
    angle = goal_heading(robot)
    cos, sin = xp.cos(angle), xp.sin(angle)
    dg = xp.sqrt((robot[:, 5] - robot[:, 0]) ** 2 + (robot[:, 6] - robot[:, 1]) ** 2)
    vx, vy = rotate(robot[:, 2], robot[:, 3], cos, sin)
    theta = robot[:, 8] - angle
    theta = xp.arctan2(xp.sin(theta), xp.cos(theta)) if xp is np else xp.atan2(xp.sin(theta), xp.cos(theta))
    robot_feats = xp.stack([dg, robot[:, 7], theta, robot[:, 4], vx, vy], -1)

    c, s = cos[:, None], sin[:, None]
    dx, dy = humans[..., 0] - robot[:, None, 0], humans[..., 1] - robot[:, None, 1]
    px, py = rotate(dx, dy, c, s)
    hvx, hvy = rotate(humans[..., 2], humans[..., 3], c, s)
    da = xp.sqrt(dx**2 + dy**2)
    radius_sum = humans[..., 4] + robot[:, None, 4]
    human_feats = xp.stack([px, py, hvx, hvy, humans[..., 4], da, radius_sum], -1)
    return robot_feats, human_feats
