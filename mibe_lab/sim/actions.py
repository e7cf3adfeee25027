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

import math
from functools import lru_cache
from typing import Any

import numpy as np

from mibe_lab.sim.angles import atan2
from mibe_lab.state import array_module

NUM_SPEEDS = 5
NUM_HEADINGS = 16
NUM_ACTIONS = 1 + NUM_SPEEDS * NUM_HEADINGS


def speeds(v_pref: float = 1.0) -> np.ndarray:
    """The 5 exponentially spaced speeds, ``(5,)`` in m/s."""
    # the C library's exp, not NumPy's: NumPy's float64 exp loop depends on the CPU (angles.py)
    exp = np.array([math.exp(k / NUM_SPEEDS) for k in range(1, NUM_SPEEDS + 1)])
    return (exp - 1.0) / (np.e - 1.0) * v_pref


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


FRAMES = ("world", "robot")
"""How an action's heading index is read: ``world`` (a world-frame angle, or a turn of the unicycle;
what the env takes) or ``robot`` (an angle from the robot's goal direction, the robot-centric frame
of ``mibe_lab.state`` that Q networks index)."""


def _check_actions(actions: np.ndarray) -> None:
    if actions.size and (
        actions.min() < 0 or actions.max() >= NUM_ACTIONS or not np.issubdtype(actions.dtype, np.integer)
    ):
        raise ValueError(f"actions must be integers in [0, {NUM_ACTIONS}); got {actions!r}")


@lru_cache(maxsize=16)
def _torch_table(v_pref: float, kinematics: str, device: Any, dtype: Any) -> Any:
    """``_table`` as a tensor, built once per device and dtype."""
    import torch

    return torch.tensor(np.array(_table(v_pref, kinematics)), dtype=dtype, device=device)


def _velocities(
    actions: Any,
    theta: Any,
    goal_angle: Any | None,
    row_v_pref: Any | None,
    v_pref: float,
    kinematics: str,
    wrap_theta: bool = True,
) -> tuple[Any, Any]:
    """The action model, written once for NumPy and torch (``action_velocities`` has the contract).

    ``goal_angle`` None reads headings in the world frame, else from that angle (robot frame);
    ``row_v_pref`` None scales speeds by ``v_pref``, else by each row's own v_pref;
    ``wrap_theta=False`` keeps a holonomic heading unwrapped (``velocities``).
    """
    xp = array_module(theta)
    if xp is np:
        table = _table(float(1.0 if row_v_pref is not None else v_pref), kinematics)
        wrap = np.mod
    else:
        table = _torch_table(
            float(1.0 if row_v_pref is not None else v_pref), kinematics, theta.device, theta.dtype
        )
        wrap = xp.remainder
    speed, angle = table[actions, 0], table[actions, 1]
    if row_v_pref is not None:
        speed = speed * row_v_pref
    if kinematics == "unicycle":
        heading = theta + angle
        new_theta = wrap(heading + np.pi, 2 * np.pi) - np.pi
    else:
        heading = angle if goal_angle is None else angle + goal_angle
        # a holonomic robot faces where it moves: the heading wrapped into (-pi, pi], the range of
        # the simulator's atan2 of the velocity
        facing = np.pi - wrap(np.pi - heading, 2 * np.pi) if wrap_theta else heading
        new_theta = xp.where(speed > 0, facing, theta)
    if speed.shape != new_theta.shape:  # world-frame actions shared by a batch of robots
        broadcast = np.broadcast_arrays if xp is np else xp.broadcast_tensors
        speed, heading, new_theta = broadcast(speed, heading, new_theta)
    velocity = xp.stack([speed * xp.cos(heading), speed * xp.sin(heading)], -1)
    return velocity, new_theta


def action_velocities(
    actions: np.ndarray, theta: np.ndarray, v_pref: float = 1.0, kinematics: str = "holonomic"
) -> tuple[np.ndarray, np.ndarray]:
    """World-frame velocity and new heading for a batch of world-frame action indices (the env's).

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
    _check_actions(actions)
    if kinematics == "holonomic":  # the same 81 velocities at every state: look them up
        velocity, heading = _world_holonomic(float(v_pref))
        return velocity[actions], np.where(actions > 0, heading[actions], theta)
    return _velocities(actions, np.asarray(theta), None, None, v_pref, kinematics)


def holonomic_action(action: int, theta: np.ndarray, v_pref: float) -> tuple[np.ndarray, np.ndarray]:
    """``action_velocities`` of one holonomic world-frame action at batch 1, for a checked ``action``.

    The same two arrays, ``(1, 2)`` and ``(1,)``, as ``action_velocities(np.array([action]), theta,
    v_pref)`` (read-only views of the action table), without the array checks and lookups that
    dominate a single env step.
    """
    velocity, heading = _world_holonomic(float(v_pref))
    return velocity[action : action + 1], (heading[action : action + 1] if action > 0 else theta)


@lru_cache(maxsize=16)
def _world_holonomic(v_pref: float) -> tuple[np.ndarray, np.ndarray]:
    """``_velocities`` of all 81 world-frame holonomic actions, read-only.

    Velocity ``(81, 2)`` and the heading ``(81,)`` each moving action turns the robot to: neither
    depends on the state.
    """
    every = np.arange(NUM_ACTIONS)
    velocity, heading = _velocities(every, np.zeros(NUM_ACTIONS), None, None, v_pref, "holonomic")
    velocity.flags.writeable = heading.flags.writeable = False
    return velocity, heading


def _goal_angle(robot: Any) -> Any:
    """Angle of the robot-to-goal vector, ``(...,)`` in rad (the robot frame's x-axis).

    NumPy arrays (the velocities the simulator is stepped with) take ``angles.atan2``, whose last
    bit is the same on every CPU; torch tensors (the planner's imagined states) take torch's
    ``atan2``, whose vectorised and scalar kernels differ in the last bit, so its operands keep the
    strided layout the shipped results were computed with (``tests/test_reproduce.py``).
    """
    xp = array_module(robot)
    if xp is np:
        return atan2(robot[..., 6] - robot[..., 1], robot[..., 5] - robot[..., 0])
    to_goal = robot[..., 5:7] - robot[..., 0:2]
    return xp.atan2(to_goal[..., 1], to_goal[..., 0])


def robot_frame_velocities(actions: Any, robot: Any, v_pref: float | None = 1.0) -> Any:
    """World velocities of holonomic actions indexed in the robot-centric frame.

    Learned Q networks see the frame whose x-axis points at the goal (``mibe_lab.state``), so their
    heading ``j`` means ``2 pi j / 16`` *from the goal direction*; this turns it back into world
    axes. NumPy or torch in, same out.

    Args:
        actions: ``(...,)`` integer indices in ``[0, 81)``, broadcast against ``robot[..., 0]``.
        robot: ``(..., 9)`` world robot states (their goal direction defines the frame).
        v_pref: preferred speed, m/s; None = each row's own (``robot[..., 7]``).

    Returns:
        ``(..., 2)`` world-frame velocities, m/s.
    """
    return velocities(actions, robot, frame="robot", v_pref=v_pref)[0]


def velocities(
    actions: Any,
    robot: Any,
    *,
    frame: str = "world",
    kinematics: str = "holonomic",
    v_pref: float | None = None,
    wrap_theta: bool = True,
) -> tuple[Any, Any]:
    """World velocity and new heading of ``actions`` taken from ``robot`` states (NumPy or torch).

    Args:
        actions: ``(...,)`` integer indices in ``[0, 81)``, broadcast against ``robot[..., 0]``.
        robot: ``(..., 9)`` world robot states.
        frame: how the indices are read (``FRAMES``); ``robot`` needs holonomic kinematics.
        kinematics: ``holonomic`` or ``unicycle``.
        v_pref: preferred speed, m/s; None = each row's own (``robot[..., 7]``).
        wrap_theta: wrap a holonomic heading into (-pi, pi] (the simulator's range). ``False`` keeps
            the world-frame table angle in [0, 2 pi), as the value lookahead has always scored its
            next states (the features see only the heading's sine and cosine, but the last bits
            differ, and the shipped tables were made that way).

    Returns:
        ``(velocity (..., 2), new_theta (...,))``, as ``action_velocities``.
    """
    if frame not in FRAMES:
        raise ValueError(f"frame={frame!r}; allowed: {FRAMES}")
    if frame == "robot" and kinematics != "holonomic":
        raise ValueError(f"frame='robot' indexes holonomic actions; kinematics={kinematics!r}")
    if array_module(robot) is np:
        robot, actions = np.asarray(robot), np.asarray(actions)
        _check_actions(actions)
    row_v_pref = robot[..., 7] if v_pref is None else None
    goal_angle = _goal_angle(robot) if frame == "robot" else None
    scale = 1.0 if v_pref is None else v_pref
    return _velocities(actions, robot[..., 8], goal_angle, row_v_pref, scale, kinematics, wrap_theta)


def next_robot(
    robot: Any,
    actions: Any,
    dt: float,
    *,
    frame: str = "world",
    kinematics: str = "holonomic",
    v_pref: float | None = None,
    wrap_theta: bool = True,
) -> Any:
    """The robot after one step of ``actions``, as ``CrowdSim.step`` moves it (NumPy or torch).

    Args:
        robot: ``(..., 9)`` world robot states.
        actions: ``(...,)`` integer indices in ``[0, 81)``, broadcast against ``robot[..., 0]`` (e.g.
            ``robot (B, 1, 9)`` with all 81 actions ``(81,)`` gives ``(B, 81, 9)``).
        dt: step length, s.
        frame: how the indices are read (``FRAMES``); ``robot`` needs holonomic kinematics.
        kinematics: ``holonomic`` or ``unicycle``.
        v_pref: preferred speed, m/s; None = each row's own (``robot[..., 7]``).
        wrap_theta: as ``velocities``.

    Returns:
        ``(..., 9)``: position + velocity * dt, the action's velocity, radius, goal and v_pref
        unchanged, the new heading of ``action_velocities``.
    """
    xp = array_module(robot)
    velocity, theta = velocities(
        actions, robot, frame=frame, kinematics=kinematics, v_pref=v_pref, wrap_theta=wrap_theta
    )
    shape = velocity.shape[:-1]
    position = robot[..., 0:2] + velocity * dt
    if xp is np:
        rest = np.broadcast_to(robot[..., 4:8], (*shape, 4))
        return np.concatenate([position, velocity, rest, theta[..., None]], -1)
    return xp.cat([position, velocity, robot[..., 4:8].expand(*shape, 4), theta[..., None]], -1)
