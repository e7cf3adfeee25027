"""Imitation warm start from ORCA demonstrations (CrowdNav, RGL).

The demonstrator is ORCA with CrowdNav's 0.15 m safety space for the invisible robot. Episodes that
end in success or collision are kept (timeouts dropped, as CrowdNav); every state's target is its
discounted return under the method's own reward, ``G_t = sum_k gamma_bar^k r_{t+k}``. Value networks
regress ``V(s_t)`` onto ``G_t``; Q networks regress ``Q(s_t, a_t)`` onto it, ``a_t`` being the
discrete action (robot-centric frame) nearest to ORCA's continuous velocity.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import torch

from mibe_lab.config import ExperimentConfig
from mibe_lab.evaluate import PHASE_SEEDS, SEED_STRIDE
from mibe_lab.policies.orca import OrcaPolicy
from mibe_lab.rollout import rollout
from mibe_lab.sim.actions import NUM_ACTIONS, robot_frame_velocities
from mibe_lab.sim.crowd import CrowdSim
from mibe_lab.train.losses import window_features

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


def warm_start(trainer: Any) -> dict[str, float]:
    """Imitation warm start of a ``Trainer``: regress V (or Q of the demonstrated action) onto ORCA returns.

    The demonstrations also seed the replay buffer and train the state predictor; the target
    network then copies the warmed-up one.
    """
    c = trainer.config
    demos = collect_demonstrations(c, c.train.imitation_episodes)
    robot, humans = window_features(demos.robot[:, None], demos.humans[:, None])
    ret = torch.as_tensor(demos.ret)
    action = torch.as_tensor(demos.action)
    steps = len(ret)
    first = last = float("nan")
    for epoch in range(c.train.imitation_epochs):
        order = torch.as_tensor(trainer.rng.permutation(steps))
        total = 0.0
        for start in range(0, steps, c.train.batch_size):
            idx = order[start : start + c.train.batch_size]
            if trainer.is_q:
                q, _ = trainer.net.q_values(robot[idx], humans[idx])
                pred = q[:, 0].gather(1, action[idx, None])[:, 0]
            else:
                pred = trainer.net.value(robot[idx], humans[idx])[:, 0]
            loss = torch.nn.functional.mse_loss(pred, ret[idx])
            trainer.optimizer.zero_grad()
            loss.backward()
            trainer.optimizer.step()
            total += float(loss.detach()) * len(idx)
        last = total / steps
        first = last if epoch == 0 else first
    # demonstrations also seed the replay buffer (CrowdNav keeps its imitation memory)
    if trainer.history == 1:
        trainer.replay.add(
            np.stack([demos.robot, demos.next_robot], 1),
            np.stack([demos.humans, demos.next_humans], 1),
            demos.action,
            demos.reward,
            demos.terminal,
        )
    if trainer.predictor is not None:
        for start in range(0, steps, c.train.batch_size):
            sl = slice(start, start + c.train.batch_size)
            p_loss = trainer.predictor.loss(
                torch.as_tensor(demos.humans[sl]), torch.as_tensor(demos.next_humans[sl])
            )
            trainer.predictor_optimizer.zero_grad()
            p_loss.backward()
            trainer.predictor_optimizer.step()
    trainer.target.load_state_dict(trainer.net.state_dict())
    trainer.counters["imitation_done"] = 1
    return {"demo_steps": steps, "first_epoch_loss": first, "last_epoch_loss": last}
