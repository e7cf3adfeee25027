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
from mibe_lab.sim.orca import BAD_HUMAN, BAD_RADIUS, BAD_ROBOT, kernel_constants, robot_orca
from mibe_lab.state import check_state


class OrcaPolicy:
    """Robot velocity from ORCA over the robot and the humans it observes."""

    name = "orca"

    def __init__(self, config: EnvConfig, safety_space: float = 0.0) -> None:
        if safety_space < 0:
            raise ValueError(f"safety_space={safety_space!r}; must be >= 0")
        self.config = config
        self.safety_space = safety_space
        self._constants: dict[int, tuple] = {}  # ORCA's float32 constants per crowd size

    def reset(self, batch_size: int, indices: np.ndarray | None = None) -> None:
        """ORCA keeps no memory between steps."""

    def act(
        self,
        robot: np.ndarray,
        humans: np.ndarray,
        live: np.ndarray | None = None,
        mask: np.ndarray | None = None,
    ) -> np.ndarray:
        """Robot velocities ``(B, 2)`` for world states ``(B, 9)``, ``(B, N, 5)`` (live rows only).

        ``mask`` ``(B, N)`` bool marks the humans present (None: all); ORCA ignores the others,
        whose entries may hold anything (a replayed crowd's empty sensing slots).
        """
        if mask is None:
            return on_live_rows(self._act, robot, humans, live)
        mask = np.asarray(mask, dtype=bool)
        if mask.shape != humans.shape[:2]:
            raise ValueError(f"mask has shape {mask.shape}; expected {humans.shape[:2]} (B, N) like humans")
        return on_live_rows(self._act, robot, humans, live, mask)

    def _act(self, robot: np.ndarray, humans: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
        check_state(robot, humans)
        present = np.ones(humans.shape[:2], dtype=bool) if mask is None else np.ascontiguousarray(mask)
        c = self.config
        constants = self._constants.get(humans.shape[1])
        if constants is None:
            constants = kernel_constants(
                c.orca_neighbor_dist,
                c.orca_max_neighbors,
                c.orca_time_horizon,
                c.time_step,
                humans.shape[1] + 1,
            )
            self._constants[humans.shape[1]] = constants
        out = np.empty((robot.shape[0], 2))
        bad = robot_orca(
            np.ascontiguousarray(robot, dtype=float),
            np.ascontiguousarray(humans, dtype=float),
            present,
            c.orca_radius_padding + self.safety_space,
            c.v_pref,
            *constants,
            out,
        )
        if bad in (BAD_ROBOT, BAD_HUMAN):
            name = "robot" if bad == BAD_ROBOT else "human"
            raise ValueError(f"{name} state holds a non-finite value; states must be finite")
        if bad == BAD_RADIUS:
            raise ValueError(
                f"radii must be > 0 (robot {robot[:, 4].min()!r}, present humans "
                f"{humans[..., 4][present].min() if present.any() else None!r})"
            )
        return out
