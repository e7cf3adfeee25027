"""The robot's discrete action set: 5 exponentially spaced speeds x 16 headings + stop = 81.

Speeds follow CrowdNav: ``v_k = (exp((k + 1) / 5) - 1) / (e - 1) * v_pref`` for k = 0..4, i.e.
0.13, 0.29, 0.48, 0.71 and 1.0 m/s at v_pref = 1 (exponential spacing gives fine control near a stop).
Index 0 is the stop action; index ``1 + k * 16 + j`` is speed ``k`` and heading ``j``.

* holonomic (the paper): heading ``j`` is the world-frame angle ``2 pi j / 16``; the velocity is set
  directly.
* unicycle (documented option, as SG-D3QN): heading ``j`` is a *turn* from
  ``rotation_limits`` (default ``-pi/4 .. pi/4`` in 16 steps) applied to the current heading theta.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any

import numpy as np

from mibe_lab.frames import array_module

NUM_SPEEDS = 5
NUM_HEADINGS = 16
NUM_ACTIONS = 1 + NUM_SPEEDS * NUM_HEADINGS


def speeds(v_pref: float = 1.0) -> np.ndarray:
    """The 5 exponentially spaced speeds, ``(5,)`` in m/s."""
    k = np.arange(1, NUM_SPEEDS + 1)
    return (np.exp(k / NUM_SPEEDS) - 1.0) / (np.e - 1.0) * v_pref


def holonomic_headings() -> np.ndarray:
    """The 16 world-frame headings ``2 pi j / 16``, ``(16,)`` in rad."""
    return np.arange(NUM_HEADINGS) * 2.0 * np.pi / NUM_HEADINGS


def unicycle_turns(rotation_limit: float = np.pi / 4) -> np.ndarray:
    """The 16 heading changes of the unicycle option, ``(16,)`` in rad."""
    return np.linspace(-rotation_limit, rotation_limit, NUM_HEADINGS)


def action_table(v_pref: float = 1.0, kinematics: str = "holonomic") -> np.ndarray:
    """Speed and angle of every action, ``(81, 2)``: ``[speed, heading-or-turn]``.

    Row 0 is stop ``[0, 0]``. A fresh array (the callers' to change); ``_table`` is the shared one.
    """
    return _table(float(v_pref), kinematics).copy()


@lru_cache(maxsize=16)
def _table(v_pref: float, kinematics: str) -> np.ndarray:
    """``action_table``, built once per ``(v_pref, kinematics)`` and read-only."""
    if v_pref <= 0:
        raise ValueError(f"v_pref={v_pref!r}; must be > 0")
    if kinematics == "holonomic":
        angles = holonomic_headings()
    elif kinematics == "unicycle":
        angles = unicycle_turns()
    else:
        raise ValueError(f"kinematics={kinematics!r}; allowed: ('holonomic', 'unicycle')")
    grid = np.stack(np.meshgrid(speeds(v_pref), angles, indexing="ij"), -1).reshape(-1, 2)
    table = np.concatenate([np.zeros((1, 2)), grid], 0)
    table.flags.writeable = False
    return table


def action_velocities(
    actions: np.ndarray, theta: np.ndarray, v_pref: float = 1.0, kinematics: str = "holonomic"
) -> tuple[np.ndarray, np.ndarray]:
    """World-frame velocity and new heading for a batch of action indices.

    Args:
        actions: ``(B,)`` integer action indices in ``[0, 81)``.
        theta: ``(B,)`` current robot headings, rad.
        v_pref: preferred speed, m/s.
        kinematics: ``holonomic`` or ``unicycle``.

    Returns:
        ``(velocity (B, 2), new_theta (B,))``. A holonomic robot faces where it moves (unchanged when
        it stops); a unicycle turns first, then moves along its new heading.
    """
    actions = np.asarray(actions)
    if actions.size and (actions.min() < 0 or actions.max() >= NUM_ACTIONS
                         or not np.issubdtype(actions.dtype, np.integer)):
        raise ValueError(f"actions must be integers in [0, {NUM_ACTIONS}); got {actions!r}")
    table = _table(float(v_pref), kinematics)
    speed, angle = table[actions, 0], table[actions, 1]
    heading = angle if kinematics == "holonomic" else theta + angle
    velocity = np.stack([speed * np.cos(heading), speed * np.sin(heading)], -1)
    if kinematics == "holonomic":
        # same convention as CrowdSim (atan2 of the velocity, in (-pi, pi])
        new_theta = np.where(speed > 0, np.arctan2(np.sin(heading), np.cos(heading)), theta)
    else:
        new_theta = np.mod(heading + np.pi, 2 * np.pi) - np.pi
    return velocity, new_theta


def robot_frame_velocities(actions: Any, robot: Any, v_pref: float = 1.0) -> Any:
    """World velocities of holonomic actions indexed in the robot-centric frame.

    Learned Q networks see the frame whose x-axis points at the goal (``mibe_lab.frames``), so their
    heading ``j`` means ``2 pi j / 16`` *from the goal direction*; this turns it back into world
    axes. NumPy or torch in, same out.

    Args:
        actions: ``(...,)`` integer indices in ``[0, 81)``, leading shape matching ``robot``'s.
        robot: ``(..., 9)`` world robot states (their goal direction defines the frame).
        v_pref: preferred speed, m/s.

    Returns:
        ``(..., 2)`` world-frame velocities, m/s.
    """
    xp = array_module(robot)
    table = _table(float(v_pref), "holonomic")
    if xp is np:
        actions = np.asarray(actions)
        speed, angle = table[actions, 0], table[actions, 1]
        rot = np.arctan2(robot[..., 6] - robot[..., 1], robot[..., 5] - robot[..., 0])
        heading = angle + rot
        return np.stack([speed * np.cos(heading), speed * np.sin(heading)], -1)
    t = xp.as_tensor(table, dtype=robot.dtype, device=robot.device)
    speed, angle = t[actions, 0], t[actions, 1]
    rot = xp.atan2(robot[..., 6] - robot[..., 1], robot[..., 5] - robot[..., 0])
    heading = angle + rot
    return xp.stack([speed * xp.cos(heading), speed * xp.sin(heading)], -1)
