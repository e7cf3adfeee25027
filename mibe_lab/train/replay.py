"""Experience replay with short history windows, so recurrent networks train on sequences.

Each stored transition keeps the world states of the last ``history`` steps up to ``s_t`` *and*
``s_{t+1}``: a window ``(history + 1, ...)``. ``window[:-1]`` is the input for ``Q(s_t, .)`` and
``window[1:]`` the input for the target at ``s_{t+1}``. Near an episode's start the window is
left-padded with copies of the first state (the robot is at rest there, so a repeated first frame
is what a stationary start looks like); beyond ``history`` steps the GRU sees a truncated past.
States are stored in world coordinates (float32) and featurised when sampled, so one buffer serves
every network.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from mibe_lab.state import HUMAN_DIM, ROBOT_DIM


class Batch(NamedTuple):
    """A sampled minibatch; windows are ``(B, history + 1, ...)`` world states."""

    robot: np.ndarray
    """``(B, H + 1, 9)``."""
    humans: np.ndarray
    """``(B, H + 1, N, 5)``."""
    action: np.ndarray
    """``(B,)`` action index taken at ``s_t`` (robot-centric frame for Q networks)."""
    reward: np.ndarray
    """``(B,)`` reward of the transition."""
    terminal: np.ndarray
    """``(B,)`` True when ``s_{t+1}`` ended the episode by collision or success (no bootstrap)."""


class ReplayBuffer:
    """A ring buffer of windowed transitions.

    Args:
        capacity: transitions kept (oldest dropped first).
        num_humans: N.
        history: steps of history per window (1 = no memory).
    """

    def __init__(self, capacity: int, num_humans: int, history: int = 1) -> None:
        if capacity < 1 or history < 1:
            raise ValueError(f"capacity={capacity}, history={history}; both must be >= 1")
        self.capacity, self.history = int(capacity), int(history)
        w = history + 1
        self.robot = np.zeros((capacity, w, ROBOT_DIM), np.float32)
        self.humans = np.zeros((capacity, w, num_humans, HUMAN_DIM), np.float32)
        self.action = np.zeros(capacity, np.int64)
        self.reward = np.zeros(capacity, np.float32)
        self.terminal = np.zeros(capacity, bool)
        self.size = 0
        self._next = 0

    def __len__(self) -> int:
        return self.size

    def add(
        self,
        robot_window: np.ndarray,
        humans_window: np.ndarray,
        action: np.ndarray,
        reward: np.ndarray,
        terminal: np.ndarray,
    ) -> None:
        """Store a batch of transitions: windows ``(B, H + 1, 9)``, ``(B, H + 1, N, 5)``."""
        count = len(action)
        if robot_window.shape[1] != self.history + 1:
            raise ValueError(f"window length {robot_window.shape[1]}; expected {self.history + 1}")
        idx = (self._next + np.arange(count)) % self.capacity
        self.robot[idx], self.humans[idx] = robot_window, humans_window
        self.action[idx], self.reward[idx], self.terminal[idx] = action, reward, terminal
        self._next = int((self._next + count) % self.capacity)
        self.size = min(self.size + count, self.capacity)

    def sample(self, batch_size: int, rng: np.random.Generator) -> Batch:
        """A uniform minibatch (with replacement)."""
        if self.size == 0:
            raise ValueError("cannot sample from an empty replay buffer")
        idx = rng.integers(0, self.size, size=batch_size)
        return Batch(
            self.robot[idx], self.humans[idx], self.action[idx], self.reward[idx], self.terminal[idx]
        )


class HistoryTracker:
    """The last ``history`` world states of each of B running episodes (for building windows)."""

    def __init__(self, batch_size: int, num_humans: int, history: int) -> None:
        self.history = history
        self.robot = np.zeros((batch_size, history, ROBOT_DIM), np.float32)
        self.humans = np.zeros((batch_size, history, num_humans, HUMAN_DIM), np.float32)

    def reset(self, indices: np.ndarray, robot: np.ndarray, humans: np.ndarray) -> None:
        """Start episodes ``indices``: the window is the first state repeated."""
        self.robot[indices] = robot[indices, None]
        self.humans[indices] = humans[indices, None]

    def windows(self, next_robot: np.ndarray, next_humans: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Windows ``(B, H + 1, ...)``: the stored history followed by the state after the step."""
        return (
            np.concatenate([self.robot, next_robot[:, None]], 1),
            np.concatenate([self.humans, next_humans[:, None]], 1),
        )

    def push(self, robot: np.ndarray, humans: np.ndarray, rows: np.ndarray) -> None:
        """Append the new state of episodes ``rows`` (drops the oldest)."""
        self.robot[rows] = np.concatenate([self.robot[rows, 1:], robot[rows, None]], 1)
        self.humans[rows] = np.concatenate([self.humans[rows, 1:], humans[rows, None]], 1)
