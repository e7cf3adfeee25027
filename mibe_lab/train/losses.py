"""The training losses: the TD regression of value and Q networks, and the state predictor's MSE.

``gamma_bar = gamma ** (dt * v_pref)`` (eq. 4). Terminal transitions (collision, success) do not
bootstrap; timeouts do (the episode could have gone on).

* value networks (CADRL, LSTM-RL, SARL): ``V(s) <- r + gamma_bar V_target(s')``;
* Q networks (RGL, SG-DQN, MIBE): double DQN, ``Q(s, a) <- r + gamma_bar Q_target(s', argmax_a'
  Q(s', a'))``: the online network picks the next action and the target network values it, which
  curbs the max operator's overestimation (van Hasselt et al., 2016).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from mibe_lab.nets.base import featurize
from mibe_lab.train.replay import Batch

LOSSES = {"mse": torch.nn.functional.mse_loss, "huber": torch.nn.functional.smooth_l1_loss}
"""``TrainConfig.loss`` -> the regression loss."""


def window_features(robot: np.ndarray, humans: np.ndarray) -> tuple[torch.Tensor, torch.Tensor]:
    """World windows ``(B, W, 9)``, ``(B, W, N, 5)`` -> robot-centric ``(B, W, 6)``, ``(B, W, N, 7)``."""
    b, w = robot.shape[:2]
    f = featurize(robot.reshape(b * w, -1), humans.reshape(b * w, *humans.shape[2:]))
    return f.robot.reshape(b, w, -1), f.humans.reshape(b, w, *f.humans.shape[1:])


def td_loss(net: Any, target: Any, batch: Batch, gamma_bar: float, loss: str = "mse") -> torch.Tensor:
    """The TD loss of one minibatch of replay windows (``TrainConfig.loss``: ``mse`` or ``huber``).

    Q networks: ``Q(s_t, .)`` reads the window's states up to ``s_t`` and ``Q(s_{t+1}, .)`` those up
    to ``s_{t+1}``, each from zero memory: exactly the window memory the policy acts with.
    """
    robot, humans = window_features(batch.robot, batch.humans)
    reward = torch.as_tensor(batch.reward)
    not_terminal = torch.as_tensor(~batch.terminal, dtype=torch.float32)
    regress = LOSSES[loss]
    if net.kind != "q":
        value = net.value(robot[:, :1], humans[:, :1])[:, 0]
        with torch.no_grad():
            next_value = target.value(robot[:, 1:], humans[:, 1:])[:, 0]
            goal = reward + gamma_bar * not_terminal * next_value
        return regress(value, goal)
    q_taken = net.final_q(robot[:, :-1], humans[:, :-1]).gather(1, torch.as_tensor(batch.action)[:, None])[
        :, 0
    ]
    with torch.no_grad():
        best = net.final_q(robot[:, 1:], humans[:, 1:]).argmax(1, keepdim=True)
        q_next = target.final_q(robot[:, 1:], humans[:, 1:]).gather(1, best)[:, 0]
        goal = reward + gamma_bar * not_terminal * q_next
    return regress(q_taken, goal)


def predictor_loss(predictor: Any, batch: Batch) -> torch.Tensor:
    """MSE of the state predictor on the last transition of each window."""
    before = torch.as_tensor(batch.humans[:, -2])
    after = torch.as_tensor(batch.humans[:, -1])
    return predictor.loss(before, after)
