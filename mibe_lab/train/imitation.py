"""Imitation warm start from ORCA demonstrations (CrowdNav, RGL).

The demonstrator is ORCA with CrowdNav's 0.15 m safety space for the invisible robot. Episodes that
end in success or collision are kept (timeouts dropped, as CrowdNav); every state's target is its
discounted return under the method's own reward, ``G_t = sum_k gamma_bar^k r_{t+k}``. Value networks
regress ``V(s_t)`` onto ``G_t``; Q networks regress ``Q(s_t, a_t)`` onto it, ``a_t`` being the
discrete action (robot-centric frame) nearest to ORCA's continuous velocity.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from mibe_lab.config import ExperimentConfig
from mibe_lab.evaluate import PHASE_SEEDS, SEED_STRIDE
from mibe_lab.policies.orca import OrcaPolicy
from mibe_lab.rollout import rollout
from mibe_lab.sim.actions import NUM_ACTIONS, robot_frame_velocities
from mibe_lab.sim.crowd import CrowdSim

DEMO_SAFETY_SPACE = 0.15
DEMO_SEED_OFFSET = 90_000
"""Demonstrations use train-phase seeds from this offset on, away from the RL episodes' seeds."""


class Demonstrations(NamedTuple):
    """Per-step demonstration data, flattened over kept episodes (world states, float32)."""

    robot: np.ndarray
    """``(S, 9)`` robot state at step t."""
    humans: np.ndarray
    """``(S, N, 5)``."""
    next_robot: np.ndarray
    next_humans: np.ndarray
    action: np.ndarray
    """``(S,)`` nearest discrete action (robot-centric index)."""
    reward: np.ndarray
    terminal: np.ndarray
    ret: np.ndarray
    """``(S,)`` discounted return from step t."""


def nearest_action(velocity: np.ndarray, robot: np.ndarray, v_pref: float) -> np.ndarray:
    """Index of the robot-centric discrete action closest to each world ``velocity`` ``(B, 2)``."""
    all_actions = np.broadcast_to(np.arange(NUM_ACTIONS), (len(robot), NUM_ACTIONS))
    robots = np.broadcast_to(robot[:, None], (len(robot), NUM_ACTIONS, robot.shape[-1]))
    candidates = robot_frame_velocities(all_actions, robots, v_pref)
    return np.argmin(((candidates - velocity[:, None]) ** 2).sum(-1), 1)


def collect_demonstrations(config: ExperimentConfig, episodes: int, batch_size: int = 500) -> Demonstrations:
    """Run the ORCA demonstrator for ``episodes`` episodes and return the kept steps."""
    env, gamma_bar = config.env, config.gamma_bar
    policy = OrcaPolicy(env, safety_space=DEMO_SAFETY_SPACE)
    start = PHASE_SEEDS["train"] + config.seed * SEED_STRIDE + DEMO_SEED_OFFSET
    parts: list[tuple] = []
    for first in range(0, episodes, batch_size):
        seeds = np.arange(start + first, start + min(first + batch_size, episodes))
        sim = CrowdSim(env, len(seeds))
        sim.reset(seeds)
        steps: list[tuple] = []
        outcome = np.full(len(seeds), "", dtype=object)
        for step in rollout(sim, policy, config.reward):
            events = step.events
            terminal = events.collision | events.success
            steps.append(
                (
                    step.live,
                    step.robot,
                    step.humans,
                    sim.robot.copy(),
                    sim.humans.copy(),
                    nearest_action(step.velocity, step.robot, env.v_pref),
                    step.reward,
                    terminal,
                )
            )
            outcome[events.collision] = "collision"
            outcome[events.success] = "success"
        keep = (outcome == "success") | (outcome == "collision")
        ret = np.zeros(len(seeds))
        for live, *rest in reversed(steps):  # discounted return, accumulated backwards
            r = rest[5]
            ret = np.where(live, r + gamma_bar * ret, ret)
            rows = live & keep
            parts.append(tuple(x[rows] for x in rest) + (ret[rows].copy(),))
    if not parts or sum(len(p[0]) for p in parts) == 0:
        raise ValueError("the ORCA demonstrator produced no successful or colliding episode")
    fields = [np.concatenate([p[i] for p in parts]) for i in range(8)]
    return Demonstrations(*(f.astype(np.float32) if f.dtype == np.float64 else f for f in fields))
