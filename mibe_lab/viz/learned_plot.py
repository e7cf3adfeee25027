"""What the trained policies do, in pictures: attention over an episode, speed along the route.

* ``episode_attention(net, robot_path, human_path)``: MIBE-DRL's attention weights (eq. 10) at every
  state of a recorded episode, each computed from the window of states the policy acts on
  (``QPlanningPolicy(memory="window")``: the state and the ``window - 1`` before it, the first
  repeated at the start), so the weights are those of the decisions it took;
* ``plot_episode_attention``: the robot's row of one layer as a heatmap, humans against time;
* ``plot_speed_profiles``: each method's speed along the route (``behaviour.speed_profile``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from matplotlib.axes import Axes

from mibe_lab.behaviour import speed_profile
from mibe_lab.nets.base import featurize


def episode_attention(
    net: Any, robot_path: np.ndarray, human_path: np.ndarray, window: int = 4
) -> np.ndarray:
    """``(T + 1, layers, N)`` the robot's attention on each human at every state of an episode.

    Raises:
        ValueError: ``window`` < 1, or paths of different lengths.
    """
    robot, humans = np.asarray(robot_path, float), np.asarray(human_path, float)
    if window < 1 or len(robot) != len(humans):
        raise ValueError(f"window={window!r} (>= 1), paths of {len(robot)} and {len(humans)} states (equal)")
    steps = len(robot)
    index = np.clip(np.arange(steps)[:, None] + np.arange(1 - window, 1)[None], 0, None)  # (T+1, W)
    flat = steps * window
    f = featurize(robot[index].reshape(flat, -1), humans[index].reshape(flat, *humans.shape[1:]))
    with torch.no_grad():
        chi = net.attention(
            f.robot.reshape(steps, window, -1), f.humans.reshape(steps, window, *f.humans.shape[1:])
        )  # (T+1, W, layers, N + 1, N + 1)
    return chi[:, -1, :, 0, 1:].numpy()


def plot_episode_attention(ax: Axes, weights: np.ndarray, dt: float, layer: int = -1) -> None:
    """Heatmap of ``weights[:, layer]`` (``episode_attention``): humans (rows) against time."""
    data = np.asarray(weights)[:, layer].T
    extent = (0, len(weights) * dt, 0.5, len(data) + 0.5)
    image = ax.imshow(data, aspect="auto", origin="lower", cmap="Reds", vmin=0, extent=extent)
    ax.set(xlabel="time (s)", ylabel="human", yticks=range(1, len(data) + 1))
    ax.figure.colorbar(image, ax=ax, label="robot's attention")


def plot_speed_profiles(ax: Axes, paths: dict[str, np.ndarray], bins: int = 10) -> None:
    """Each label's speed (m/s) in each tenth of the route covered, one line per recorded robot path."""
    centres = (np.arange(bins) + 0.5) / bins
    for label, robot_path in paths.items():
        ax.plot(centres, speed_profile(robot_path, bins), marker="o", label=label)
    ax.set(xlabel="share of the route covered", ylabel="speed (m/s)", ylim=(0, None))
    ax.legend(fontsize=8)
