"""ORCA as the robot's policy: the paper's model-driven baseline.

The robot runs ORCA seeing every human, but humans do not see the robot (CrowdNav's invisible
setting). ORCA assumes the others take half of the avoidance effort; here they take none, which is
why a reciprocal method collides where a learned one need not. CrowdNav's settings: radius padded by
0.01 m (+ ``safety_space``), neighbour distance 10 m, 10 neighbours, time horizon 5 s, max speed
v_pref, preferred velocity towards the goal capped at v_pref.
"""

from __future__ import annotations

import numpy as np

from mibe_lab.config import EnvConfig
from mibe_lab.policies.base import on_live_rows
from mibe_lab.sim.crowd import preferred_velocity
from mibe_lab.sim.orca import orca_velocities_unchecked
from mibe_lab.state import check_state


class OrcaPolicy:
    """Robot velocity from ORCA over the robot and the humans it observes."""

    name = "orca"

    def __init__(self, config: EnvConfig, safety_space: float = 0.0) -> None:
        if safety_space < 0:
            raise ValueError(f"safety_space={safety_space!r}; must be >= 0")
        self.config = config
        self.safety_space = safety_space

    def reset(self, batch_size: int, indices: np.ndarray | None = None) -> None:
        """ORCA keeps no memory between steps."""

    def act(self, robot: np.ndarray, humans: np.ndarray, live: np.ndarray | None = None) -> np.ndarray:
        """Robot velocities ``(B, 2)`` for world states ``(B, 9)``, ``(B, N, 5)`` (live rows only)."""
        return on_live_rows(self._act, robot, humans, live)

    def _act(self, robot: np.ndarray, humans: np.ndarray) -> np.ndarray:
        check_state(robot, humans)
        for name, state in (("robot", robot), ("human", humans)):
            if not np.isfinite(state).all():
                raise ValueError(f"{name} state holds a non-finite value; states must be finite")
        if (robot[:, 4] <= 0).any() or (humans[..., 4] <= 0).any():
            raise ValueError(
                f"radii must be > 0 (robot {robot[:, 4].min()!r}, humans "
                f"{humans[..., 4].min() if humans.size else None!r})"
            )
        c = self.config
        pad = c.orca_radius_padding + self.safety_space
        positions = np.concatenate([robot[:, None, :2], humans[..., :2]], 1)
        velocities = np.concatenate([robot[:, None, 2:4], humans[..., 2:4]], 1)
        pref = np.zeros_like(positions)  # the robot cannot know the humans' goals
        pref[:, 0] = preferred_velocity(robot[:, :2], robot[:, 5:7], c.v_pref)
        radii = np.concatenate([robot[:, None, 4], humans[..., 4]], 1) + pad
        max_speeds = np.concatenate([robot[:, None, 7], np.full(humans.shape[:2], c.v_pref)], 1)
        # the state was checked above and every array here is built from it: skip ORCA's own checks
        new = orca_velocities_unchecked(
            positions,
            velocities,
            pref,
            radii,
            max_speeds,
            neighbor_dist=c.orca_neighbor_dist,
            max_neighbors=c.orca_max_neighbors,
            time_horizon=c.orca_time_horizon,
            dt=c.time_step,
            agents=1,
        )  # the robot alone: the humans' are not used
        return np.asarray(new[:, 0], dtype=float)
