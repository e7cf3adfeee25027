"""The one act -> step -> record loop that evaluation, imitation and training share.

``rollout(sim, policy)`` steps a batched ``CrowdSim`` with ``policy`` and yields one ``Step`` per
batched step: the states before it, the velocities acted, the simulator's events, the episodes that
were still running, and (with a ``reward_config``) each episode's reward for the step. The caller
records what it needs between steps; it may also reset finished episodes there, and the loop goes
on with the reset crowd (training's endless stream of episodes). With ``until_done=True`` the loop
stops once every episode of the batch has ended (evaluation, demonstrations).

``reference_scene()`` is the crowd the notebooks explain the equations on: test crowd 0 of
``general_dense`` after a few ORCA steps, so that every human has a velocity and a history.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from mibe_lab.config import PHASE_SEEDS, EnvConfig, RewardConfig, scenario_config
from mibe_lab.inductive_bias.rewards import reward as reward_fn
from mibe_lab.policies.base import Policy
from mibe_lab.policies.orca import OrcaPolicy
from mibe_lab.sim.crowd import CrowdSim
from mibe_lab.sim.events import StepEvents
from mibe_lab.sim.real_crowd import RealCrowdSim


@dataclass(frozen=True)
class Step:
    """One batched step of a rollout."""

    robot: np.ndarray
    """``(B, 9)`` world robot states before the step (a copy)."""
    humans: np.ndarray
    """``(B, N, 5)`` world human states before the step (a copy)."""
    velocity: np.ndarray
    """``(B, 2)`` the policy's velocities (0 for episodes that had already ended)."""
    events: StepEvents
    """What the step did (collision, success, timeout, separations ...)."""
    live: np.ndarray
    """``(B,)`` bool, the episodes still running before the step."""
    reward: np.ndarray | None
    """``(B,)`` the step's reward (``rewards.reward``), or None without a ``reward_config``."""
    mask: np.ndarray | None = None
    """``(B, N)`` the humans the robot saw before the step (a real crowd's ``RealCrowdSim.mask``), or
    None where every human is present (the simulator)."""


def rollout(
    sim: CrowdSim | RealCrowdSim,
    policy: Policy,
    reward_config: RewardConfig | None = None,
    *,
    until_done: bool = True,
) -> Iterator[Step]:
    """Step ``sim`` with ``policy`` and yield every batched ``Step`` (see the module docstring).

    The policy acts on the live episodes only (``Policy.act(..., live=...)``); ``sim.robot`` and
    ``sim.humans`` after a yielded step are the states after it. A simulator with a ``mask`` of the
    humans seen (a real crowd's ``RealCrowdSim``) passes it on: ``Policy.act(..., mask=...)``.
    """
    config = sim.config
    while not (until_done and sim.done.all()):
        live = ~sim.done
        robot, humans = sim.robot.copy(), sim.humans.copy()
        mask = getattr(sim, "mask", None)
        if mask is None:
            velocity = policy.act(robot, humans, live=live)
        else:
            mask = mask.copy()
            velocity = policy.act(robot, humans, live=live, mask=mask)
        events = sim.step(velocity)
        reward = None
        if reward_config is not None:  # the simulator's own states: no second validation
            reward = np.asarray(
                reward_fn(
                    reward_config,
                    robot,
                    humans,
                    sim.robot,
                    sim.humans,
                    events,
                    config.time_step,
                    mask=mask,
                    validate=False,
                )
            )
        yield Step(robot, humans, velocity, events, live, reward, mask)


REFERENCE_CROWD = PHASE_SEEDS["test"]
"""Seed of the notebooks' reference scene: test crowd 0."""
REFERENCE_STEPS = 8
"""ORCA steps the reference scene has run (2 s at 0.25 s), so the humans move and have a history."""


def reference_scene(
    config: EnvConfig | None = None, steps: int = REFERENCE_STEPS, seed: int = REFERENCE_CROWD
) -> CrowdSim:
    """The notebooks' reference crowd: ``seed`` (test crowd 0) after ``steps`` ORCA robot steps.

    Returns the one-episode simulator, so that a notebook can read ``sim.robot`` / ``sim.humans``
    or step on from there. ``config`` defaults to ``general_dense``.
    """
    if not isinstance(steps, int) or steps < 0:
        raise ValueError(f"steps={steps!r}; must be an int >= 0")
    config = config or scenario_config("general_dense")
    sim = CrowdSim(config, 1)
    sim.reset([seed])
    orca = OrcaPolicy(config)
    for _ in range(steps):
        if sim.done.all():
            break
        sim.step(orca.act(sim.robot, sim.humans))
    return sim
