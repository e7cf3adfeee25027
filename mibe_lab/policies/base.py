"""What every policy provides: ``reset`` at episode start and a batched ``act``.

Policies see the world-frame state arrays of ``mibe_lab.state`` and return world-frame robot
velocities; learned policies convert to the robot-centric frame themselves (one shared transform).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np


@dataclass(frozen=True)
class Decision:
    """What a discrete-action policy chose at one step, for a batch of ``B`` episodes."""

    velocity: np.ndarray
    """``(B, 2)`` world-frame robot velocities, m/s (what ``act`` returns)."""
    action: np.ndarray
    """``(B,)`` int64 indices into the 81 actions, read in ``frame``: ``sim.actions.velocities(action,
    robot, frame=frame)`` gives ``velocity`` back. 0 (stop) on rows that were not live."""
    value: np.ndarray
    """``(B,)`` the value that chose the action (lookahead ``r + gamma_bar V(s')``, or the planned
    Q); NaN on rows that were not live (no decision was made there)."""
    frame: str
    """``world`` (value policies: the env's indices) or ``robot`` (Q policies: indices from the
    goal direction, as the Q network outputs them); ``sim.actions.FRAMES``."""
    margin: np.ndarray | None = None
    """``(B,)`` how near the choice came to another (``tree_search.decision_margin``): the best
    score minus the runner-up, the smallest such gap of a tree search; NaN on rows not live."""


def decision_margins(policy: object, batch: int) -> np.ndarray:
    """``(B,)`` the margin of ``policy``'s last choice.

    ``Decision.margin`` of a learned policy, ``last_margin`` of a wrapper that chooses itself (the
    shield), inf for a policy with no discrete choice (ORCA's velocity is continuous in its float64
    input).
    """
    own = getattr(policy, "last_margin", None)
    if own is None:
        decision = getattr(policy, "last_decision", None)
        own = None if decision is None else decision.margin
    if own is None or len(own) != batch:
        return np.full(batch, np.inf)
    return np.asarray(own, dtype=float)


class Policy(Protocol):
    """A batched robot policy."""

    name: str

    def reset(self, batch_size: int, indices: np.ndarray | None = None) -> None:
        """Forget per-episode memory (e.g. a GRU hidden state) for ``indices`` (default: all)."""

    def act(self, robot: np.ndarray, humans: np.ndarray, live: np.ndarray | None = None) -> np.ndarray:
        """Robot velocities ``(B, 2)`` (m/s, world frame) for states ``(B, 9)``, ``(B, N, 5)``.

        ``live`` ``(B,)`` marks the episodes still running; the others get velocity 0 and cost
        nothing (evaluation stops planning for finished episodes).
        """


def on_live_rows(
    act: Callable[..., np.ndarray],
    robot: np.ndarray,
    humans: np.ndarray,
    live: np.ndarray | None,
    *rows: np.ndarray,
) -> np.ndarray:
    """Run a stateless ``act`` on the live rows only; finished rows get velocity 0.

    ``rows`` are further per-row arrays (a mask of present humans, say), passed on sliced alike.
    """
    if live is None or np.all(live):
        return act(robot, humans, *rows)
    out = np.zeros((len(robot), 2))
    idx = np.nonzero(live)[0]
    if len(idx):
        out[idx] = act(robot[idx], humans[idx], *(r[idx] for r in rows))
    return out


class Standing:
    """A robot that never moves: what walks into it says how the crowd treats an obstacle.

    Replayed people (``mibe_lab.sim.real_crowd``, ``replay`` mode) walk through it; ORCA humans who
    see it walk around it.
    """

    name = "standing"

    def reset(self, batch_size: int, indices: np.ndarray | None = None) -> None:
        """No memory."""

    def act(
        self,
        robot: np.ndarray,
        humans: np.ndarray,
        live: np.ndarray | None = None,
        mask: np.ndarray | None = None,
    ) -> np.ndarray:
        """Velocity 0 for every row."""
        return np.zeros((len(robot), 2))
