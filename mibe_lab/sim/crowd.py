"""The batched crowd simulator: B episodes x N humans stepped as arrays.

Humans run ORCA among themselves and cannot see the robot (CrowdNav's invisible-robot setting); the
robot's velocity comes from outside (a policy). One ``step`` moves every live episode by ``dt``:

1. humans' new velocities from ORCA on the *current* state (RVO2's update order), positions += v dt;
2. the robot moves with the given velocity;
3. events from the states before and after, as ``mibe_lab.sim.events.step_events`` defines them
   (collision by closest approach during the step, success within the robot radius of the goal,
   timeout, discomfort);
4. humans that reached their goal either stay (``humans_stop_at_goal``) or get a new goal in the
   square; the old goal is recorded as a turning point.

Finished episodes are frozen until ``reset`` is called for them; their events stay False.
Steps 1-3 run as one compiled call (``mibe_lab.sim.fused_step``), checked against the NumPy
reference functions named above.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from mibe_lab.config import EnvConfig
from mibe_lab.sim.angles import atan2
from mibe_lab.sim.events import StepEvents
from mibe_lab.sim.fused_step import advance
from mibe_lab.sim.orca import orca_velocities
from mibe_lab.sim.scenarios import sample_humans, sample_new_goal
from mibe_lab.state import HUMAN_DIM, ROBOT_DIM


def preferred_velocity(position: np.ndarray, goal: np.ndarray, v_pref: float) -> np.ndarray:
    """Vector to the goal capped at ``v_pref`` (CrowdNav's ORCA preferred velocity), ``(..., 2)``."""
    delta = goal - position
    dist = np.sqrt((delta**2).sum(-1, keepdims=True))
    scale = np.where(dist > v_pref, v_pref / np.maximum(dist, 1e-12), 1.0)
    return delta * scale


class CrowdSim:
    """B independent episodes of one scene, held as arrays.

    Attributes:
        robot: ``(B, 9)`` world robot state (see ``mibe_lab.state``).
        humans: ``(B, N, 5)`` world human states.
        human_goals: ``(B, N, 2)`` current human goals.
        steps: ``(B,)`` steps taken in the current episode.
        done: ``(B,)`` the episode has ended.
        seeds: ``(B,)`` seed of each episode.
        turning_points: per episode, a list of ``(step, human, x, y)`` for every re-sampled goal.
    """

    def __init__(self, config: EnvConfig, batch_size: int) -> None:
        if not isinstance(batch_size, (int, np.integer)) or batch_size < 1:
            raise ValueError(f"batch_size={batch_size!r}; must be an int >= 1")
        self.config = config
        self.batch_size = int(batch_size)
        n = config.num_humans
        self.robot = np.zeros((batch_size, ROBOT_DIM))
        self.humans = np.zeros((batch_size, n, HUMAN_DIM))
        self.human_goals = np.zeros((batch_size, n, 2))
        self.steps = np.zeros(batch_size, dtype=np.int64)
        self.done = np.ones(batch_size, dtype=bool)
        self.seeds = np.zeros(batch_size, dtype=np.int64)
        self.turning_points: list[list[tuple[int, int, float, float]]] = [[] for _ in range(batch_size)]
        self._rngs: list[np.random.Generator] = [np.random.default_rng(0)] * batch_size
        c = config
        self._radii = np.full((batch_size, n), c.human_radius + c.orca_radius_padding)
        self._max_speeds = np.full((batch_size, n), c.v_pref)
        # float32 ORCA constants computed as orca_velocities does (bit-identical results)
        f32 = np.float32
        self._orca_constants = (
            f32(c.orca_neighbor_dist) * f32(c.orca_neighbor_dist),
            int(min(c.orca_max_neighbors, max(n - 1, 0))),
            f32(1.0) / f32(c.orca_time_horizon),
            f32(1.0) / f32(c.time_step),
        )

    @property
    def num_humans(self) -> int:
        """N, humans per episode."""
        return self.config.num_humans

    @property
    def time(self) -> np.ndarray:
        """``(B,)`` elapsed time of each episode, s."""
        return self.steps * self.config.time_step

    def reset(self, seeds: Sequence[int], indices: Sequence[int] | None = None) -> None:
        """Start new episodes.

        Args:
            seeds: one seed per reset episode; the crowd depends only on it.
            indices: which batch slots to reset (default: all, in order).
        """
        indices = list(range(self.batch_size)) if indices is None else [int(i) for i in indices]
        seeds = [int(s) for s in seeds]
        if len(seeds) != len(indices):
            raise ValueError(f"got {len(seeds)} seeds for {len(indices)} episodes; need one each")
        c = self.config
        for index, seed in zip(indices, seeds, strict=True):
            if not 0 <= index < self.batch_size:
                raise ValueError(f"episode index {index} outside [0, {self.batch_size})")
            rng = np.random.default_rng(seed)
            starts, goals = sample_humans(c, rng)
            self._rngs[index] = rng
            self.seeds[index] = seed
            self.humans[index] = 0.0
            self.humans[index, :, :2] = starts
            self.humans[index, :, 4] = c.human_radius
            self.human_goals[index] = goals
            gx, gy = c.robot_goal
            px, py = c.robot_start
            self.robot[index] = (
                px,
                py,
                0.0,
                0.0,
                c.robot_radius,
                gx,
                gy,
                c.v_pref,
                float(atan2(gy - py, gx - px)),
            )
            self.steps[index] = 0
            self.done[index] = False
            self.turning_points[index] = []

    def human_velocities(self) -> np.ndarray:
        """``(B, N, 2)`` humans' next velocities from ORCA among themselves (robot invisible)."""
        c = self.config
        pref = preferred_velocity(self.humans[..., :2], self.human_goals, c.v_pref)
        return orca_velocities(
            self.humans[..., :2],
            self.humans[..., 2:4],
            pref,
            self._radii,
            self._max_speeds,
            neighbor_dist=c.orca_neighbor_dist,
            max_neighbors=c.orca_max_neighbors,
            time_horizon=c.orca_time_horizon,
            dt=c.time_step,
        )

    def step(self, robot_velocity: np.ndarray, robot_theta: np.ndarray | None = None) -> StepEvents:
        """Advance every live episode by one time step.

        Args:
            robot_velocity: ``(B, 2)`` world-frame robot velocity for this step, m/s.
            robot_theta: ``(B,)`` robot heading after the step (default: the velocity's direction,
                unchanged when standing still).

        Returns:
            The step's ``StepEvents`` (as ``step_events`` defines them); rows of already finished
            episodes are all False.

        The new states go into new ``robot`` and ``humans`` arrays: arrays read before the step
        keep the states before it (the env and the rollout rely on this instead of copying).
        """
        velocity = np.asarray(robot_velocity, dtype=float)
        if velocity.shape != (self.batch_size, 2):
            raise ValueError(
                f"robot_velocity must be finite with shape ({self.batch_size}, 2); got shape {velocity.shape}"
            )
        c = self.config
        live = ~self.done
        b, n = self.batch_size, self.num_humans
        next_robot, next_humans = np.empty_like(self.robot), np.empty_like(self.humans)
        separation, human_goal_dist = np.empty((b, n)), np.empty((b, n))
        min_sep, goal_dist = np.empty(b), np.empty(b)
        flags, reached = np.empty((4, b), dtype=bool), np.empty((b, n), dtype=bool)
        n_reached = advance(
            self.robot,
            self.humans,
            self.human_goals,
            velocity,
            live,
            c.human_radius + c.orca_radius_padding,
            c.v_pref,
            *self._orca_constants,
            c.time_step,
            self.steps,
            c.max_steps,
            c.d_safe,
            next_robot,
            next_humans,
            separation,
            min_sep,
            goal_dist,
            human_goal_dist,
            flags,
            reached,
        )
        if n_reached < 0:  # nothing has changed yet
            raise ValueError(
                f"robot_velocity must be finite with shape ({self.batch_size}, 2); got a non-finite value"
            )
        if robot_theta is None:
            moving = (velocity**2).sum(-1) > 0
            heading = atan2(velocity[:, 1], velocity[:, 0])
            next_robot[:, 8] = np.where(moving & live, heading, self.robot[:, 8])
        else:
            next_robot[:, 8] = np.where(live, robot_theta, self.robot[:, 8])
        collision, success, timeout, discomfort = flags
        self.robot, self.humans = next_robot, next_humans
        self.steps += live
        if n_reached:
            self._update_goals(reached)
        events = StepEvents(collision, success, timeout, discomfort, separation, min_sep, goal_dist)
        self.done |= events.done
        return events

    def _update_goals(self, reached: np.ndarray) -> None:
        """Re-sample goals of humans that reached theirs (unless they stop there)."""
        if self.config.humans_stop_at_goal:
            return
        for b, i in zip(*np.nonzero(reached), strict=True):
            old = self.human_goals[b, i].copy()
            self.turning_points[b].append((int(self.steps[b]), int(i), float(old[0]), float(old[1])))
            self.human_goals[b, i] = sample_new_goal(self.config, self.humans[b, i, :2], self._rngs[b])
