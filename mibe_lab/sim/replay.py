"""Replayed crowds: the recorded pedestrians of a real-crowd scene on the simulator's time grid.

A scene's tracks (``recordings.scene_tracks``) become one ``Timeline``: every resampled track piece
is a column, present (finite) on the steps it spans and NaN elsewhere; the recordings of one scene
(``univ``: students001 then students003) follow each other with a gap, so nobody from one meets
anybody from the other. On it:

* **The focus region** is where the scene is annotated densely: the box between the 10th and 90th
  percentiles of all annotated positions (``FOCUS_PERCENTILES``), per axis.
* **An episode** (``sample_episode``) is fixed by its seed: a start step with at least
  ``MIN_PEOPLE`` pedestrians inside the focus region and ``TIME_LIMIT`` of recording left; a robot
  start drawn uniformly in the region and a goal ``ROUTE_LENGTH`` away in a uniform direction, also
  in the region (the simulator's 8 m across its circle); a start closer than ``START_CLEARANCE`` to
  a pedestrian (centre to centre) is drawn again.
* **The time limit** is the simulator's 25 s for the same 8 m route (``TIME_LIMIT``): about three
  times the straight-line time at 1 m/s, so a robot that waits for a gap has time to, and one
  that freezes is counted as a timeout.
* **Pedestrians who appear next to the robot** (a track starting mid-scene, at an entrance or out
  of an occlusion) cannot be avoided at their first step. For ``GRACE_STEPS`` steps after a piece
  starts, ``in_grace`` marks it, and a contact with it does not count as a collision.
* **Sensing** (``sense``): the policies were trained on 5 or 10 humans. They see the ``k`` nearest
  present pedestrians within ``SENSING_RANGE`` of the robot, as ``(B, k, 5)`` states with a mask
  (the networks' own, ``mibe_lab.nets.base``); ``crowded`` marks the steps where more were in range
  than the policy sees.

Errors name the bad value: an unknown scene, a sensing range or ``k`` <= 0, a scene that cannot
supply an episode.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from mibe_lab.sim.fused_replay import first_route
from mibe_lab.sim.recordings import SCENES, resample, scene_tracks

FOCUS_PERCENTILES = (10.0, 90.0)
"""Percentiles of the annotated positions, per axis, that bound a scene's focus region."""
MIN_PEOPLE = 5
"""Pedestrians that must be inside the focus region at an episode's start."""
ROUTE_LENGTH = 8.0
"""Robot start to goal, m: the simulator's route across its 4 m circle."""
START_CLEARANCE = 1.0
"""A robot start closer than this to a pedestrian (centre to centre, m) is drawn again."""
TIME_LIMIT = 25.0
"""Seconds per episode: the simulator's general_dense limit for the same 8 m route."""
GRACE_STEPS = 4
"""Steps (1 s at 0.25 s) after a track piece starts during which contact with it does not count."""
SENSING_RANGE = 10.0
"""Robot centre to pedestrian centre, m, within which a pedestrian can be seen: the simulator's
humans stay within its 10 m square, so a trained policy never saw one farther away."""
HUMAN_RADIUS = 0.3
"""The radius a recorded pedestrian is given, m (the simulator's)."""
RECORDING_GAP = 10.0
"""Seconds between the end of one recording and the start of the next on a scene's timeline."""
MAX_TRIES = 1024
"""Draws of a start step and route before ``sample_episode`` gives up."""
DRAWS = 64
"""Start steps and routes ``sample_episode`` draws at once (a multiple divides ``MAX_TRIES``)."""


@dataclass(frozen=True)
class Timeline:
    """A scene's pedestrians on the grid ``k * dt``: column ``p`` is one resampled track piece."""

    scene: str
    dt: float
    positions: np.ndarray
    """``(T, P, 2)`` m, NaN where piece ``p`` is absent."""
    velocities: np.ndarray
    """``(T, P, 2)`` m/s, NaN where absent (forward differences: ``p[t+1] = p[t] + v[t] dt``)."""
    starts: np.ndarray
    """``(P,)`` the first step of each piece."""
    focus: tuple[float, float, float, float]
    """``(x_min, x_max, y_min, y_max)`` of the focus region, m."""

    @property
    def steps(self) -> int:
        """T, the steps of the timeline."""
        return self.positions.shape[0]

    def present(self, step: int) -> np.ndarray:
        """``(P,)`` bool: the pieces on the scene at ``step``."""
        return np.isfinite(self.positions[step, :, 0])

    def in_focus(self, points: np.ndarray) -> np.ndarray:
        """``(...,)`` bool: points ``(..., 2)`` inside the focus region (NaN: False)."""
        x0, x1, y0, y1 = self.focus
        x, y = points[..., 0], points[..., 1]
        return (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)

    def in_grace(self, step: int, grace_steps: int = GRACE_STEPS) -> np.ndarray:
        """``(P,)`` bool: pieces that started within the last ``grace_steps`` steps (contact is excused)."""
        return (self.starts <= step) & (step < self.starts + grace_steps)


def build_timeline(scene: str, dt: float = 0.25, folder: Path | None = None) -> Timeline:
    """The ``Timeline`` of one of ``recordings.SCENES`` (see the module docstring).

    Raises:
        ValueError: an unknown scene, or ``dt`` not positive.
    """
    if scene not in SCENES:
        raise ValueError(f"scene={scene!r}; allowed: {', '.join(SCENES)}")
    if not dt > 0:
        raise ValueError(f"dt={dt!r}; must be > 0")
    tracks = scene_tracks(scene, folder)
    pieces, offset = [], 0
    for stem in SCENES[scene]:
        last = offset
        for (recording, _), track in tracks.items():
            if recording != stem:
                continue
            for times, positions, velocities in resample(track, dt):
                first = int(round(times[0] / dt)) + offset
                pieces.append((first, positions, velocities))
                last = max(last, first + len(times))
        offset = last + int(round(RECORDING_GAP / dt))
    n_steps = max(first + len(p) for first, p, _ in pieces)
    positions = np.full((n_steps, len(pieces), 2), np.nan)
    velocities = np.full((n_steps, len(pieces), 2), np.nan)
    starts = np.empty(len(pieces), dtype=np.int64)
    for column, (first, p, v) in enumerate(pieces):
        positions[first : first + len(p), column] = p
        velocities[first : first + len(p), column] = v
        starts[column] = first
    annotated = np.concatenate([t.positions for t in tracks.values()])
    lo, hi = np.percentile(annotated, FOCUS_PERCENTILES, axis=0)
    focus = (float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1]))
    return Timeline(scene, float(dt), positions, velocities, starts, focus)


@lru_cache(maxsize=8)
def timeline(scene: str, dt: float = 0.25) -> Timeline:
    """``build_timeline`` of the shipped recordings, built once per scene and step."""
    return build_timeline(scene, dt)


@dataclass(frozen=True)
class Episode:
    """One replayed episode, fixed by its seed."""

    seed: int
    start_step: int
    robot_start: np.ndarray
    """``(2,)`` m."""
    robot_goal: np.ndarray
    """``(2,)`` m."""


def start_steps(line: Timeline, time_limit: float = TIME_LIMIT) -> np.ndarray:
    """The steps an episode may start at: ``MIN_PEOPLE`` in focus and ``time_limit`` of recording left."""
    in_focus = line.in_focus(line.positions).sum(1)
    last = line.steps - int(np.ceil(time_limit / line.dt))
    return np.flatnonzero(in_focus[: max(last, 0)] >= MIN_PEOPLE)


def sample_episode(
    line: Timeline, seed: int, time_limit: float = TIME_LIMIT, candidates: np.ndarray | None = None
) -> Episode:
    """The episode of ``seed`` on ``line`` (the module docstring says how it is drawn).

    ``candidates`` are ``start_steps(line, time_limit)`` where the caller has them already.

    Raises:
        ValueError: the scene has no start step with ``MIN_PEOPLE`` in focus, or no clear route
            was found in ``MAX_TRIES`` draws.
    """
    candidates = start_steps(line, time_limit) if candidates is None else candidates
    if not len(candidates):
        raise ValueError(
            f"scene {line.scene!r} has no step with {MIN_PEOPLE} pedestrians in its focus region and "
            f"{time_limit} s of recording left"
        )
    rng = np.random.default_rng(seed)
    x0, x1, y0, y1 = line.focus
    focus = np.array(line.focus)
    for _ in range(0, MAX_TRIES, DRAWS):  # most draws fail the goal test: draw them together
        steps = candidates[rng.integers(len(candidates), size=DRAWS)]
        u = rng.random(3 * DRAWS)  # the stream of rng.uniform(x0, x1, DRAWS), (y0, y1), angle
        i = first_route(line.positions, steps, u, focus, ROUTE_LENGTH, START_CLEARANCE)
        if i >= 0:
            px, py = x0 + (x1 - x0) * u[i], y0 + (y1 - y0) * u[DRAWS + i]
            angle = -math.pi + 2 * math.pi * u[2 * DRAWS + i]
            goal = (px + ROUTE_LENGTH * math.cos(angle), py + ROUTE_LENGTH * math.sin(angle))
            return Episode(int(seed), int(steps[i]), np.array([px, py]), np.array(goal))
    raise ValueError(
        f"scene {line.scene!r}: no route of {ROUTE_LENGTH} m in the focus region {line.focus} "
        f"clear of pedestrians in {MAX_TRIES} draws (seed {seed})"
    )


def episodes(line: Timeline, count: int, first_seed: int, time_limit: float = TIME_LIMIT) -> list[Episode]:
    """``count`` episodes, seeds ``first_seed ...``, no more than the scene has start steps.

    Each is drawn from its own seed, so two can share a start step (with different routes), and
    episodes whose windows overlap share pedestrians: a scene's episodes are not independent.

    Raises:
        ValueError: ``count`` < 1, or more episodes than the scene has start steps.
    """
    capacity = len(start_steps(line, time_limit))
    if not 1 <= count <= capacity:
        raise ValueError(
            f"count={count!r}; scene {line.scene!r} supplies 1 to {capacity} episodes "
            f"(its start steps with {MIN_PEOPLE} pedestrians in focus)"
        )
    return [sample_episode(line, first_seed + i, time_limit) for i in range(count)]


@dataclass(frozen=True)
class Sensed:
    """What a policy sees of a replayed crowd, and what it misses."""

    humans: np.ndarray
    """``(B, k, 5)`` world states ``px, py, vx, vy, radius`` (nearest first; zeros where masked)."""
    mask: np.ndarray
    """``(B, k)`` bool, True where a pedestrian fills the slot."""
    in_range: np.ndarray
    """``(B,)`` pedestrians within the sensing range."""
    columns: np.ndarray
    """``(B, k)`` which pedestrian (index on the ``positions`` axis) fills each slot, -1 where none."""

    @property
    def crowded(self) -> np.ndarray:
        """``(B,)`` bool: more pedestrians in range than the policy sees."""
        return self.in_range > self.humans.shape[1]


def sense(
    robot_xy: np.ndarray,
    positions: np.ndarray,
    velocities: np.ndarray,
    k: int,
    sensing_range: float = SENSING_RANGE,
    radius: float = HUMAN_RADIUS,
) -> Sensed:
    """The ``k`` nearest present pedestrians within ``sensing_range`` of each robot.

    Args:
        robot_xy: ``(B, 2)`` robot centres, m.
        positions: ``(B, P, 2)`` pedestrian centres, NaN where absent.
        velocities: ``(B, P, 2)`` their velocities.
        k: slots the policy has (the humans it was trained on).
        sensing_range: centre-to-centre distance, m.
        radius: the radius given to every pedestrian, m.

    Raises:
        ValueError: ``k`` < 1 or ``sensing_range`` <= 0, naming the value.
    """
    if not (isinstance(k, (int, np.integer)) and k >= 1):
        raise ValueError(f"k={k!r}; must be an int >= 1 (the humans the policy was trained on)")
    if not sensing_range > 0:
        raise ValueError(f"sensing_range={sensing_range!r}; must be > 0 m")
    if positions.shape[1] < k:  # fewer pedestrians on the timeline than slots: absent columns
        pad = ((0, 0), (0, k - positions.shape[1]), (0, 0))
        positions = np.pad(positions, pad, constant_values=np.nan)
        velocities = np.pad(velocities, pad, constant_values=np.nan)
    distance = np.hypot(*(positions - robot_xy[:, None, :]).transpose(2, 0, 1))
    distance = np.where(np.isfinite(distance) & (distance <= sensing_range), distance, np.inf)
    order = np.argsort(distance, axis=1, kind="stable")[:, :k]
    b = np.arange(len(robot_xy))[:, None]
    chosen = distance[b, order]
    mask = np.isfinite(chosen)
    humans = np.zeros((len(robot_xy), k, 5))
    humans[..., :2] = np.where(mask[..., None], positions[b, order], 0.0)
    humans[..., 2:4] = np.where(mask[..., None], velocities[b, order], 0.0)
    humans[..., 4] = np.where(mask, radius, 0.0)
    columns = np.where(mask, order, -1)
    return Sensed(humans, mask, np.isfinite(distance).sum(1), columns)
