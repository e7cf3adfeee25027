"""How the robot moved: per-episode behaviour metrics from a trajectory.

The paper's metrics (success, time, safety rate) say whether and how fast the robot arrived; these
say *how* it got there, so that a policy that waits can be told from one that goes around.
``episode_behaviour(robot_path, human_path, time_step)`` returns one value per ``COLUMNS`` entry:

* ``path_ratio``: path length over the straight start-goal distance (1 = straight);
* ``mean_speed``: mean executed speed over the steps, m/s;
* ``slow_fraction``: share of steps slower than ``SLOW_SPEED`` (creeping or waiting);
* ``heading_change``: total absolute turn of the direction of motion, rad, summed over consecutive
  moving steps (a step at or below ``MOVING`` m/s has no direction and is skipped);
* ``mean_jerk``: mean norm of the third difference of position, ``|a_t - a_{t-1}| / dt``, with
  ``a_t = (v_t - v_{t-1}) / dt`` from the executed velocities (the start at rest), m/s^3;
* ``apf_angle``: mean angle, degrees, between the executed velocity and the APF resultant force of
  eq. 16 at the state before the step (the paper's constants, ``RewardConfig()``), over the moving
  steps where the force has a direction;
* ``first_third_time``: time until the robot is first within two thirds of its starting distance to
  the goal, s (nan if it never is);
* ``intimate_fraction`` and ``personal_fraction``: share of steps that end with a human's edge within
  ``INTIMATE`` = 0.45 m and ``PERSONAL`` = 1.2 m of the robot's edge (the proxemic zones of the
  social-navigation literature);
* ``min_ttc``: the smallest time to collision, s, over the states after each step and over humans,
  were both to keep their velocities (0 when touching, inf when no course meets).

Positions and velocities are the sampled states ``mibe_lab.state.ROBOT_FIELDS`` /
``HUMAN_FIELDS``: ``robot_path`` is ``(T + 1, 9)`` from the start state, ``human_path``
``(T + 1, N, 5)``. A human whose radius is 0 or not finite at a step is absent there (padding, or
a recorded pedestrian not on the scene) and ignored at that step.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from mibe_lab.config import RewardConfig
from mibe_lab.inductive_bias import apf

SLOW_SPEED = 0.3
"""Robot speeds below this (m/s) count as slow steps: creeping or waiting."""
MOVING = 1e-3
"""Speeds (m/s) at or below this have no direction of motion (``heading_change``, ``apf_angle``)."""
INTIMATE = 0.45
"""Edge-to-edge distance (m) of the intimate zone."""
PERSONAL = 1.2
"""Edge-to-edge distance (m) of the personal zone."""
COLUMNS = (
    "path_ratio",
    "mean_speed",
    "slow_fraction",
    "heading_change",
    "mean_jerk",
    "apf_angle",
    "first_third_time",
    "intimate_fraction",
    "personal_fraction",
    "min_ttc",
)
"""The per-episode behaviour metrics, in the order ``episodes_<scene>.csv`` stores them."""
_PAPER_APF = RewardConfig()


def _wrap(angle: np.ndarray) -> np.ndarray:
    return (angle + math.pi) % (2 * math.pi) - math.pi


def time_to_collision(rel_pos: np.ndarray, rel_vel: np.ndarray, reach: np.ndarray) -> np.ndarray:
    """Time until ``|rel_pos + t rel_vel| = reach`` first holds for ``t >= 0``, elementwise.

    ``rel_pos`` and ``rel_vel`` are ``(..., 2)`` (the human relative to the robot), ``reach`` the sum
    of the radii ``(...)``. 0 where the discs already touch; inf where the relative course never
    comes within ``reach``.
    """
    c = (rel_pos**2).sum(-1) - reach**2
    a = (rel_vel**2).sum(-1)
    b = (rel_pos * rel_vel).sum(-1)
    disc = b * b - a * c
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (-b - np.sqrt(np.maximum(disc, 0.0))) / a
    meets = (disc >= 0) & (a > 0) & (t >= 0)
    return np.where(c <= 0, 0.0, np.where(meets, t, np.inf))


def episode_behaviour(
    robot_path: np.ndarray,
    human_path: np.ndarray,
    time_step: float,
    *,
    reward: RewardConfig = _PAPER_APF,
) -> dict[str, float]:
    """The ``COLUMNS`` metrics of one episode (see the module docstring).

    Raises:
        ValueError: when the paths' shapes disagree, or ``time_step`` is not positive.
    """
    robot = np.asarray(robot_path, dtype=np.float64)
    humans = np.asarray(human_path, dtype=np.float64)
    if robot.ndim != 2 or robot.shape[1] != 9 or len(robot) < 1:
        raise ValueError(f"robot_path has shape {robot.shape}; expected (T + 1, 9) with T >= 0")
    if humans.ndim != 3 or humans.shape[0] != robot.shape[0] or humans.shape[2] != 5:
        raise ValueError(f"human_path has shape {humans.shape}; expected ({robot.shape[0]}, N, 5)")
    if not time_step > 0:
        raise ValueError(f"time_step={time_step!r}; must be > 0")
    steps = len(robot) - 1
    nan = float("nan")
    start, goal = robot[0, 0:2], robot[0, 5:7]
    straight = float(np.hypot(*(goal - start)))
    length = float(np.hypot(*np.diff(robot[:, 0:2], axis=0).T).sum())
    velocity = robot[1:, 2:4]
    speed = np.hypot(velocity[:, 0], velocity[:, 1])
    moving = speed > MOVING

    heading = np.arctan2(velocity[moving, 1], velocity[moving, 0])
    turn = float(np.abs(_wrap(np.diff(heading))).sum()) if len(heading) > 1 else 0.0
    with_start = np.concatenate([robot[:1, 2:4] * 0.0, velocity])  # at rest before the first step
    accel = np.diff(with_start, axis=0) / time_step
    jerk = np.hypot(*(np.diff(accel, axis=0) / time_step).T) if steps >= 2 else np.zeros(0)

    present = np.isfinite(humans[..., 4]) & (humans[..., 4] > 0)  # (T + 1, N), per step
    seen = present.any(0)
    crowd, present = np.where(present[..., None], humans, 0.0)[:, seen], present[:, seen]
    angle = nan
    if steps and crowd.shape[1]:
        force = np.asarray(apf.field(reward, robot[:-1], crowd[:-1], present[:-1]))
    elif steps:
        force = np.asarray(apf.attractive_force(robot[:-1], delta=reward.delta, attraction=reward.attraction))
    if steps:
        norm = np.hypot(force[:, 0], force[:, 1])
        use = moving & (norm > apf.FORCE_EPS)
        if use.any():
            cos = (force[use] * velocity[use]).sum(-1) / (norm[use] * speed[use])
            angle = float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))).mean())

    to_goal = np.hypot(*(goal - robot[:, 0:2]).T)
    reached = np.flatnonzero(to_goal <= straight * 2 / 3)
    first_third = float(reached[0] * time_step) if len(reached) else nan

    intimate = personal = nan
    ttc = math.inf
    if steps:
        if crowd.shape[1]:
            rel = crowd[1:, :, 0:2] - robot[1:, None, 0:2]
            reach = crowd[1:, :, 4] + robot[1:, None, 4]
            edge = np.where(present[1:], np.hypot(rel[..., 0], rel[..., 1]) - reach, np.inf)
            nearest = edge.min(-1)
            meet = time_to_collision(rel, crowd[1:, :, 2:4] - robot[1:, None, 2:4], reach)
            ttc = float(np.where(present[1:], meet, np.inf).min())
        else:
            nearest = np.full(steps, np.inf)
        intimate = float((nearest < INTIMATE).mean())
        personal = float((nearest < PERSONAL).mean())
    return {
        "path_ratio": length / straight if straight > 0 else nan,
        "mean_speed": float(speed.mean()) if steps else nan,
        "slow_fraction": float((speed < SLOW_SPEED).mean()) if steps else nan,
        "heading_change": turn,
        "mean_jerk": float(jerk.mean()) if len(jerk) else nan,
        "apf_angle": angle,
        "first_third_time": first_third,
        "intimate_fraction": intimate,
        "personal_fraction": personal,
        "min_ttc": ttc,
    }


def batch_behaviour(
    robot_paths: Sequence[np.ndarray], human_paths: Sequence[np.ndarray], time_step: float
) -> dict[str, np.ndarray]:
    """``episode_behaviour`` of every episode: one ``(E,)`` array per ``COLUMNS`` entry."""
    rows = [episode_behaviour(r, h, time_step) for r, h in zip(robot_paths, human_paths, strict=True)]
    return {k: np.array([row[k] for row in rows], dtype=np.float64) for k in COLUMNS}


def summary(columns: dict[str, np.ndarray], steps: np.ndarray, success: np.ndarray) -> dict[str, float]:
    """One evaluation's behaviour, one number per ``COLUMNS`` entry.

    Step-weighted means of the per-step shares and the speed; means over the successful episodes
    of ``path_ratio`` and ``first_third_time``; means over all episodes of the rest, except
    ``min_ttc``: its median, since it is inf where no course meets.
    """
    steps = np.asarray(steps, dtype=np.float64)
    success = np.asarray(success, dtype=bool)
    out: dict[str, float] = {}
    for key in COLUMNS:
        values = np.asarray(columns[key], dtype=np.float64)
        if key in ("mean_speed", "slow_fraction", "intimate_fraction", "personal_fraction"):
            keep = np.isfinite(values) & (steps > 0)
            out[key] = float(np.average(values[keep], weights=steps[keep])) if keep.any() else math.nan
        elif key in ("path_ratio", "first_third_time"):
            keep = success & np.isfinite(values)
            out[key] = float(values[keep].mean()) if keep.any() else math.nan
        elif key == "min_ttc":
            out[key] = float(np.median(values)) if len(values) else math.nan
        else:
            keep = np.isfinite(values)
            out[key] = float(values[keep].mean()) if keep.any() else math.nan
    return out


def speed_profile(robot_path: np.ndarray, bins: int = 10) -> np.ndarray:
    """Mean executed speed, m/s, in each of ``bins`` equal stretches of the route covered.

    A step counts in the stretch of the route fraction covered at its start, ``1 - d_goal / d_start``
    clipped to [0, 1]; a stretch the episode never drove in is nan.

    Raises:
        ValueError: ``bins`` < 1 or a malformed path.
    """
    if bins < 1:
        raise ValueError(f"bins={bins!r}; must be >= 1")
    robot = np.asarray(robot_path, dtype=np.float64)
    if robot.ndim != 2 or robot.shape[1] != 9:
        raise ValueError(f"robot_path has shape {robot.shape}; expected (T + 1, 9)")
    goal = robot[0, 5:7]
    start = float(np.hypot(*(goal - robot[0, 0:2])))
    covered = 1 - np.hypot(*(goal - robot[:-1, 0:2]).T) / start if start > 0 else np.ones(len(robot) - 1)
    index = np.minimum((np.clip(covered, 0.0, 1.0) * bins).astype(int), bins - 1)
    speed = np.hypot(robot[1:, 2], robot[1:, 3])
    out = np.full(bins, np.nan)
    for b in range(bins):
        if (index == b).any():
            out[b] = float(speed[index == b].mean())
    return out
