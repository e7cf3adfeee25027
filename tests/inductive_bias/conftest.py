"""Hand-made scenes shared by the inductive-bias tests (states in the layout of mibe_lab.state).

The helpers reach the tests through the session fixture ``scenes`` (pytest runs with
``--import-mode=importlib``, so test modules cannot import a sibling module).
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
import torch

from mibe_lab.sim.events import step_events


def robot_state(px, py, vx=0.0, vy=0.0, *, radius=0.3, goal=(0.0, 4.0), v_pref=1.0, theta=math.pi / 2):
    """One robot, ``(1, 9)`` float64."""
    return np.array([[px, py, vx, vy, radius, goal[0], goal[1], v_pref, theta]], dtype=np.float64)


def human_states(*humans):
    """Humans as ``(px, py)``, ``(px, py, vx, vy)`` or ``(px, py, vx, vy, r)``; ``(1, N, 5)``."""
    rows = []
    for h in humans:
        h = tuple(h) + (0.0, 0.0, 0.3)[len(h) - 2 :] if len(h) < 5 else tuple(h)
        rows.append(h)
    return np.array([rows], dtype=np.float64).reshape(1, len(rows), 5)


def advance(robot, humans, robot_velocity, dt=0.25):
    """The states after one step: the robot moves with ``robot_velocity``, humans with theirs."""
    next_robot = robot.copy()
    next_robot[:, 2:4] = robot_velocity
    next_robot[:, 0:2] += dt * next_robot[:, 2:4]
    next_humans = humans.copy()
    next_humans[..., 0:2] += dt * humans[..., 2:4]
    return next_robot, next_humans


def transition(robot, humans, robot_velocity, dt=0.25, *, timed_out=None, mask=None):
    """``(robot, humans, next_robot, next_humans, events)`` of one hand-made step."""
    next_robot, next_humans = advance(robot, humans, robot_velocity, dt)
    events = step_events(robot, humans, next_robot, next_humans, d_safe=0.2, timed_out=timed_out, mask=mask)
    return robot, humans, next_robot, next_humans, events


def to_torch(*arrays, dtype=torch.float64):
    """NumPy arrays to torch (bool arrays stay bool)."""
    out = []
    for a in arrays:
        t = torch.from_numpy(np.asarray(a))
        out.append(t if t.dtype == torch.bool else t.to(dtype))
    return tuple(out)


@pytest.fixture(scope="session")
def scenes():
    """The helpers above as one namespace."""
    return SimpleNamespace(
        robot_state=robot_state,
        human_states=human_states,
        advance=advance,
        transition=transition,
        to_torch=to_torch,
    )
