"""What tree search (eq. 25) plans with, built from a trained network and the environment.

``inductive_bias.tree_search.plan`` takes plain callables on world states; these adapters make them
from a contract Q network (``mibe_lab.nets.base``) and from the environment's reward and terminal
test, so that the search itself knows nothing of networks.
"""

from __future__ import annotations

from typing import Any

import torch

from mibe_lab.config import EnvConfig, RewardConfig
from mibe_lab.inductive_bias.rewards import reward
from mibe_lab.inductive_bias.tree_search import QFn, RewardFn
from mibe_lab.nets.base import featurize
from mibe_lab.sim.events import step_events

Tensor = torch.Tensor


def network_q_fn(net: Any) -> QFn:
    """Wrap a contract Q network (``mibe_lab.nets.base``) as a world-state ``q_fn``.

    World states are featurised into the robot-centric frame with a time axis of length 1; the
    network's hidden state (``(M, N + 1, H)`` or None) is passed in and returned.
    """
    if net.kind != "q":
        raise ValueError(f"network kind {net.kind!r}; tree search needs a Q network (kind 'q')")

    def q_fn(robot: Tensor, humans: Tensor, mask: Tensor | None, hidden: Tensor | None):
        f = featurize(robot, humans, mask)
        m = None if f.mask is None else f.mask.unsqueeze(1)
        q, new_hidden = net.q_values(f.robot.unsqueeze(1), f.humans.unsqueeze(1), m, hidden)
        return q[:, -1], new_hidden

    return q_fn


def environment_reward_fn(reward_config: RewardConfig, env_config: EnvConfig) -> RewardFn:
    """The environment's own reward and terminal test (``rewards.reward``, ``events.step_events``)."""

    def reward_fn(
        robot: Tensor, humans: Tensor, next_robot: Tensor, next_humans: Tensor, mask: Tensor | None
    ):
        events = step_events(robot, humans, next_robot, next_humans, d_safe=env_config.d_safe, mask=mask)
        r = reward(
            reward_config,
            robot,
            humans,
            next_robot,
            next_humans,
            events,
            env_config.time_step,
            mask=mask,
            validate=False,
        )  # states of the planner's own
        return r, events.collision | events.success

    return reward_fn
