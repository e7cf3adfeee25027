"""The simulator's contract over a recorded crowd: ``RealCrowdSim``, and ``simulator`` that picks one.

``RealCrowdSim(config, B)`` holds ``B`` episodes of one real-crowd scene (``config.scenario`` in
``REAL_SCENES``) with the attributes and methods of ``CrowdSim``, so that ``rollout``, ``evaluate``,
the tree search and the shield run on it unchanged. An episode's pedestrians are the recorded track
pieces that overlap its time window (``episode_pedestrians``); how they move is
``config.human_mode``:

* ``replay``: as recorded. Replayed people cannot react, so a collision is the robot's fault by
  construction.
* ``orca``: ORCA agents (the simulator's ``orca_velocities``) seeded from the recording. Each
  enters where and when its piece does (one on the scene at the episode's start, where the
  recording has it then), heads for the last recorded position of its piece at its own mean
  recorded speed, and leaves once it is there and its recorded time is over (until then it waits
  at its goal, as a standing person does). With ``config.robot_visible`` the robot is one more
  agent they avoid; otherwise they cannot see it, as in the simulator.

What the robot sees and what counts:

* ``robot`` ``(B, 9)``: the robot, placed by the episode's seed (``replay.sample_episode``);
* ``humans`` ``(B, N, 5)`` and ``mask`` ``(B, N)``: ``N = config.num_humans`` slots filled by the
  nearest present pedestrians within ``config.sensing_range`` (``replay.sense``). A pedestrian keeps
  its slot while it stays among the nearest ``N`` (``keep_slots``), so that a recurrent network's
  per-slot memory follows one person, as a tracker's identities would. An observed velocity is the
  motion over the last step (what the simulator's humans carry), 0 at a pedestrian's first step:
  the robot never sees where a pedestrian will go;
* ``crowd`` ``(B, W, 5)``: every pedestrian of the episode (NaN rows where absent), what the events
  and the behaviour metrics measure against;
* one ``step``: the robot moves with the given velocity, the humans move one step, and the events
  (``events.step_events``) are taken against every pedestrian present before and after the step,
  seen or not, except those within ``replay.GRACE_STEPS`` of appearing (``Timeline.in_grace``),
  who count for neither collision nor discomfort; the episode times out at ``config.time_limit``.
  So ``StepEvents.separation`` is ``(B, W)``, one column per pedestrian of the episode, not
  ``(B, N)``; finished rows are frozen, with no events and infinite separations.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from mibe_lab.config import EnvConfig
from mibe_lab.sim import fused_replay
from mibe_lab.sim.angles import atan2
from mibe_lab.sim.crowd import CrowdSim
from mibe_lab.sim.events import StepEvents
from mibe_lab.sim.orca import orca_velocities
from mibe_lab.sim.replay import (
    GRACE_STEPS,
    MIN_PEOPLE,
    Episode,
    Timeline,
    sample_episode,
    start_steps,
    timeline,
)
from mibe_lab.state import HUMAN_DIM, ROBOT_DIM

ARRIVAL = 0.3
"""An ORCA pedestrian within this distance of its goal, m, has arrived (a human radius)."""
MIN_SPEED = 0.05
"""The slowest preferred speed an ORCA pedestrian gets, m/s (a standing person's track)."""


def keep_slots(previous: np.ndarray, chosen: np.ndarray) -> np.ndarray:
    """Slot assignment that keeps identities: ``(B, k)`` pedestrian ids per slot, -1 for none.

    ``chosen`` ``(B, k)`` are the ids to be seen now (nearest first, -1 padding); ``previous`` the
    assignment of the last step. An id seen before keeps its slot; the others fill the free slots
    in order of distance.
    """
    out = np.full_like(chosen, -1)
    for b in range(len(chosen)):
        placed = np.zeros(chosen.shape[1], dtype=bool)
        for slot, pid in enumerate(previous[b]):
            if pid >= 0:
                hit = np.flatnonzero(chosen[b] == pid)
                if len(hit):
                    out[b, slot], placed[hit[0]] = pid, True
        free = iter(np.flatnonzero(out[b] < 0))
        for j, pid in enumerate(chosen[b]):
            if pid >= 0 and not placed[j]:
                out[b, next(free)] = pid
    return out


def piece_ends(line: Timeline) -> np.ndarray:
    """``(P,)`` the last step of each track piece."""
    return line.starts + np.isfinite(line.positions[..., 0]).sum(0) - 1


def episode_pedestrians(
    line: Timeline, start_step: int, steps: int, ends: np.ndarray | None = None
) -> np.ndarray:
    """The pieces on the scene at some step of ``start_step .. start_step + steps``, by first step.

    ``ends`` are ``piece_ends(line)`` where the caller has them already.
    """
    ends = piece_ends(line) if ends is None else ends
    ids = np.flatnonzero((line.starts <= start_step + steps) & (ends >= start_step))
    return ids[np.argsort(line.starts[ids], kind="stable")]


def episode_width(line: Timeline, steps: int) -> int:
    """The most pedestrians any episode of ``steps`` steps on ``line`` has (``episode_pedestrians``)."""
    ends, starts = piece_ends(line), line.starts
    first = np.arange(max(line.steps - steps, 1))
    counts = ((starts[None] <= first[:, None] + steps) & (ends[None] >= first[:, None])).sum(1)
    return max(int(counts.max()), 1)


class RealCrowdSim:
    """``B`` episodes of one real-crowd scene (the module docstring gives the contract).

    ``line`` replaces the scene's shipped recording (a hand-built ``Timeline``, say).

    Raises:
        ValueError: a scene that is not a real one.
    """

    def __init__(self, config: EnvConfig, batch_size: int, line: Timeline | None = None) -> None:
        if not config.real:
            raise ValueError(f"scenario={config.scenario!r} is simulated; RealCrowdSim takes a real scene")
        if not isinstance(batch_size, (int, np.integer)) or batch_size < 1:
            raise ValueError(f"batch_size={batch_size!r}; must be an int >= 1")
        self.config, self.batch_size = config, int(batch_size)
        self.line = timeline(config.scenario, config.time_step) if line is None else line
        self._ends = piece_ends(self.line)
        self._candidates = start_steps(self.line, config.time_limit)
        b, n, w = self.batch_size, config.num_humans, episode_width(self.line, config.max_steps)
        self.robot = np.zeros((b, ROBOT_DIM))
        self.humans = np.zeros((b, n, HUMAN_DIM))
        self.mask = np.zeros((b, n), dtype=bool)
        self.slots = np.full((b, n), -1, dtype=np.int64)
        """``(B, N)`` which pedestrian (timeline column) fills each slot, -1 for none."""
        self.ids = np.full((b, w), -1, dtype=np.int64)
        """``(B, W)`` the timeline column of each of an episode's pedestrians, -1 padding."""
        self.crowd = np.full((b, w, HUMAN_DIM), np.nan)
        self.goals = np.full((b, w, 2), np.nan)
        """``orca`` mode: where each pedestrian heads (its piece's last recorded position)."""
        self.speeds = np.zeros((b, w))
        """``orca`` mode: each pedestrian's preferred speed (its piece's mean recorded speed)."""
        self.start_step = np.zeros(b, dtype=np.int64)
        """``(B,)`` the recording's step at each episode's start."""
        self.crowded_steps = np.zeros(b, dtype=np.int64)
        """``(B,)`` states of the episode with more pedestrians in range than the robot sees."""
        self.steps = np.zeros(b, dtype=np.int64)
        self.done = np.ones(b, dtype=bool)
        self.seeds = np.zeros(b, dtype=np.int64)
        self.turning_points: list[list[tuple[int, int, float, float]]] = [[] for _ in range(b)]

    @property
    def num_humans(self) -> int:
        """N, the slots the robot sees through."""
        return self.config.num_humans

    @property
    def time(self) -> np.ndarray:
        """``(B,)`` elapsed time of each episode, s."""
        return self.steps * self.config.time_step

    def reset(self, seeds: Sequence[int], indices: Sequence[int] | None = None) -> None:
        """Start the episodes of ``seeds`` (``replay.sample_episode``) in slots ``indices`` (default all)."""
        indices = list(range(self.batch_size)) if indices is None else [int(i) for i in indices]
        seeds = [int(s) for s in seeds]
        if len(seeds) != len(indices):
            raise ValueError(f"got {len(seeds)} seeds for {len(indices)} episodes; need one each")
        limit, candidates = self.config.time_limit, self._candidates
        self.start([sample_episode(self.line, seed, limit, candidates) for seed in seeds], indices)

    def start(self, episodes: Sequence[Episode], indices: Sequence[int] | None = None) -> None:
        """Start the given ``episodes`` (``reset`` draws them from their seeds) in slots ``indices``."""
        indices = list(range(self.batch_size)) if indices is None else [int(i) for i in indices]
        if len(episodes) != len(indices):
            raise ValueError(f"got {len(episodes)} episodes for {len(indices)} slots; need one each")
        c, line = self.config, self.line
        last = line.steps - 1 - c.max_steps
        for index, episode in zip(indices, episodes, strict=True):
            if not 0 <= index < self.batch_size:
                raise ValueError(f"episode index {index} outside [0, {self.batch_size})")
            if not 0 <= episode.start_step <= last:
                raise ValueError(
                    f"start_step={episode.start_step}; the recording has {c.time_limit} s left only "
                    f"from steps 0 to {last}"
                )
            (px, py), (gx, gy) = episode.robot_start, episode.robot_goal
            theta = float(atan2(gy - py, gx - px))
            self.robot[index] = (px, py, 0.0, 0.0, c.robot_radius, gx, gy, c.v_pref, theta)
            self.seeds[index], self.start_step[index] = episode.seed, episode.start_step
            self.steps[index], self.done[index] = 0, False
            self.slots[index], self.crowded_steps[index] = -1, 0
            self.turning_points[index] = []
            ids = episode_pedestrians(line, episode.start_step, c.max_steps, self._ends)
            self.ids[index] = -1
            self.ids[index, : len(ids)] = ids
            if c.human_mode == "orca":
                self._seed_agents(index, ids)
        rows = np.asarray(indices, dtype=np.int64)
        self.crowd[rows] = self._recorded(self.start_step[rows], self.ids[rows])
        self._observe(rows)

    def _seed_agents(self, index: int, ids: np.ndarray) -> None:
        """``orca`` mode: each pedestrian's goal and preferred speed, from its recorded piece."""
        line = self.line
        self.goals[index], self.speeds[index] = np.nan, 0.0
        for j, pid in enumerate(ids):
            self.goals[index, j] = line.positions[self._ends[pid], pid]
            speed = np.hypot(*line.velocities[line.starts[pid] : self._ends[pid] + 1, pid].T)
            self.speeds[index, j] = max(float(np.nanmean(speed)) if len(speed) else 0.0, MIN_SPEED)

    def _recorded(self, step: np.ndarray, ids: np.ndarray) -> np.ndarray:
        """``(R, W, 5)`` recorded states of pedestrians ``ids`` ``(R, W)`` at ``step`` ``(R,)`` (NaN: absent).

        The velocity is the motion over the step before (0 at a piece's first step).
        """
        out = np.empty((*ids.shape, HUMAN_DIM))
        step = np.ascontiguousarray(step, dtype=np.int64)
        line = self.line
        radius = self.config.human_radius
        fused_replay.recorded_states(line.positions, line.velocities, ids, step, radius, out)
        return out

    def _observe(self, rows: np.ndarray) -> None:
        """Fill ``humans``, ``mask`` and ``slots`` of ``rows`` from their ``crowd``."""
        c = self.config
        fused_replay.observe(
            self.robot,
            self.crowd,
            self.ids,
            np.ascontiguousarray(rows, dtype=np.int64),
            float(c.sensing_range),
            float(c.human_radius),
            self.slots,
            self.humans,
            self.mask,
            self.crowded_steps,
        )

    def _orca_move(self) -> np.ndarray:
        """``orca`` mode: ``crowd`` one ORCA step on (present pedestrians only), ``(B, W, 5)``."""
        c, crowd = self.config, self.crowd
        present = np.isfinite(crowd[..., 0])
        pos = np.where(present[..., None], crowd[..., :2], 0.0)
        vel = np.where(present[..., None], crowd[..., 2:4], 0.0)
        delta = np.where(present[..., None], self.goals - pos, 0.0)
        dist = np.hypot(delta[..., 0], delta[..., 1])
        pref = delta * np.where(dist > self.speeds, self.speeds / np.maximum(dist, 1e-12), 1.0)[..., None]
        radii = np.full(present.shape, c.human_radius + c.orca_radius_padding)
        speeds = self.speeds.copy()
        if c.robot_visible:  # one more agent, moving as it does, that the others avoid
            pos = np.concatenate([pos, self.robot[:, None, :2]], 1)
            vel = np.concatenate([vel, self.robot[:, None, 2:4]], 1)
            pref = np.concatenate([pref, self.robot[:, None, 2:4]], 1)
            radii = np.concatenate([radii, self.robot[:, 4:5] + c.orca_radius_padding], 1)
            speeds = np.concatenate([speeds, np.full((len(pos), 1), c.v_pref)], 1)
            present = np.concatenate([present, np.ones((len(pos), 1), dtype=bool)], 1)
        new = orca_velocities(
            pos,
            vel,
            pref,
            radii,
            speeds,
            neighbor_dist=c.orca_neighbor_dist,
            max_neighbors=c.orca_max_neighbors,
            time_horizon=c.orca_time_horizon,
            dt=c.time_step,
            mask=present,
        )[:, : crowd.shape[1]]
        after = crowd.copy()
        after[..., :2] += new * c.time_step
        after[..., 2:4] = new
        return after

    def _orca_enter_leave(self, after: np.ndarray, now: np.ndarray) -> np.ndarray:
        """``orca`` mode: who leaves (arrived, recorded time over) and who enters at step ``now``."""
        ids = self.ids
        safe = np.maximum(ids, 0)
        arrived = np.hypot(*(after[..., :2] - self.goals).transpose(2, 0, 1)) <= ARRIVAL
        after[arrived & (self._ends[safe] < now[:, None])] = np.nan
        entering = (ids >= 0) & (self.line.starts[safe] == now[:, None])
        recorded = self._recorded(now, ids)
        return np.where(entering[..., None], recorded, after)

    def step(self, robot_velocity: np.ndarray, robot_theta: np.ndarray | None = None) -> StepEvents:
        """Advance every live episode by one step (``CrowdSim.step``'s contract; module docstring)."""
        velocity = np.asarray(robot_velocity, dtype=float)
        if velocity.shape != (self.batch_size, 2) or not np.isfinite(velocity).all():
            raise ValueError(
                f"robot_velocity must be finite with shape ({self.batch_size}, 2); got shape {velocity.shape}"
            )
        c, live = self.config, ~self.done
        now = self.start_step + self.steps
        if c.human_mode == "replay" and robot_theta is None:
            return self._replay_step(velocity, live, now)
        before = self.crowd
        ahead = np.where(live, now + 1, -1)  # a finished row reads nothing (it may end the recording)
        after = self._orca_move() if c.human_mode == "orca" else self._recorded(ahead, self.ids)
        next_robot = self.robot.copy()
        next_robot[:, :2] += np.where(live[:, None], velocity * c.time_step, 0.0)
        next_robot[:, 2:4] = np.where(live[:, None], velocity, self.robot[:, 2:4])
        if robot_theta is None:
            moving = (velocity**2).sum(-1) > 0
            heading = atan2(velocity[:, 1], velocity[:, 0])
            next_robot[:, 8] = np.where(moving & live, heading, self.robot[:, 8])
        else:
            next_robot[:, 8] = np.where(live, robot_theta, self.robot[:, 8])
        b = self.batch_size
        separation, out = np.empty((b, self.ids.shape[1])), np.empty((6, b))
        fused_replay.crowd_events(
            self.robot,
            next_robot,
            before,
            after,
            self.ids,
            self.line.starts,
            now,
            GRACE_STEPS,
            live,
            self.steps + 1 >= c.max_steps,
            float(c.d_safe),
            separation,
            out,
        )
        flags = out[:4] > 0.5
        events = StepEvents(*flags, separation, out[4].copy(), out[5].copy())
        if c.human_mode == "orca":
            after = self._orca_enter_leave(after, ahead)
        self.robot = next_robot
        self.crowd = np.where(live[:, None, None], after, before)
        self.steps += live
        rows = np.flatnonzero(live)
        if len(rows):  # into new arrays: those read before the step keep its states (CrowdSim's rule)
            self.humans, self.mask, self.slots = self.humans.copy(), self.mask.copy(), self.slots.copy()
            self._observe(rows)
        self.done |= events.done
        return events

    def _replay_step(self, velocity: np.ndarray, live: np.ndarray, now: np.ndarray) -> StepEvents:
        """``step`` in replay mode, the robot facing its velocity: one compiled call."""
        c, b = self.config, self.batch_size
        next_robot, next_crowd = np.empty_like(self.robot), np.empty_like(self.crowd)
        separation, out = np.empty((b, self.ids.shape[1])), np.empty((6, b))
        humans, mask, slots = self.humans.copy(), self.mask.copy(), self.slots.copy()
        fused_replay.replay_advance(
            self.robot,
            velocity,
            live,
            self.ids,
            self.crowd,
            self.line.positions,
            self.line.velocities,
            self.line.starts,
            now,
            self.steps,
            GRACE_STEPS,
            c.max_steps,
            c.time_step,
            c.human_radius,
            c.d_safe,
            c.sensing_range,
            next_robot,
            next_crowd,
            separation,
            out,
            slots,
            humans,
            mask,
            self.crowded_steps,
        )
        flags = out[:4] > 0.5
        events = StepEvents(flags[0], flags[1], flags[2], flags[3], separation, out[4], out[5])
        self.robot, self.crowd = next_robot, next_crowd
        self.humans, self.mask, self.slots = humans, mask, slots
        self.steps += live
        self.done |= flags[0] | flags[1] | flags[2]
        return events


def check_supply(config: EnvConfig, episodes: int) -> None:
    """Raise ``ValueError`` when ``config``'s real scene cannot supply ``episodes`` episodes.

    A scene supplies as many as it has start steps (``replay.start_steps``), a bound on how far
    its recording can be spread: each episode is drawn from its own seed, so start steps can
    repeat below it too (``replay.episodes``).
    """
    line = timeline(config.scenario, config.time_step)
    supply = len(start_steps(line, config.time_limit))
    if episodes > supply:
        raise ValueError(
            f"episodes={episodes!r}; scene {config.scenario!r} supplies at most {supply} "
            f"(its start steps with {MIN_PEOPLE} pedestrians in focus and {config.time_limit} s left)"
        )


def simulator(config: EnvConfig, batch_size: int) -> CrowdSim | RealCrowdSim:
    """The simulator of ``config``'s scene: ``CrowdSim`` if simulated, ``RealCrowdSim`` if recorded."""
    return RealCrowdSim(config, batch_size) if config.real else CrowdSim(config, batch_size)
