"""Gymnasium front-ends to the batched simulator: one episode, or many following VectorEnv rules.

* ``CrowdNavEnv``: a ``gymnasium.Env`` (passes ``gymnasium.utils.env_checker.check_env``).
* ``CrowdNavVectorEnv``: a ``gymnasium.vector.VectorEnv`` stepping ``num_envs`` episodes as arrays,
  with ``NEXT_STEP`` autoreset (the step after an episode ends returns the new episode's first
  observation with reward 0).

Observation: ``{"robot": (9,), "humans": (N, 5)}`` world-frame arrays (``mibe_lab.state``), and in a
real-crowd scene ``"mask": (N,)``, 1 where a slot holds a pedestrian the robot sees; action:
``Discrete(81)`` (``mibe_lab.sim.actions``). An episode that ends in a collision or success is
``terminated``; one that runs out of time is ``truncated`` (it could have gone on). The reward is
``mibe_lab.inductive_bias.rewards.reward`` with the configured kind: the same function planners use.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from mibe_lab.config import EnvConfig, RewardConfig
from mibe_lab.inductive_bias.rewards import reward as reward_fn
from mibe_lab.sim.actions import NUM_ACTIONS, action_velocities, holonomic_action
from mibe_lab.sim.crowd import CrowdSim
from mibe_lab.sim.events import StepEvents
from mibe_lab.sim.real_crowd import RealCrowdSim, simulator
from mibe_lab.state import HUMAN_DIM, ROBOT_DIM


def _observation_space(config: EnvConfig) -> spaces.Dict:
    fields = {
        "robot": spaces.Box(-np.inf, np.inf, (ROBOT_DIM,), np.float64),
        "humans": spaces.Box(-np.inf, np.inf, (config.num_humans, HUMAN_DIM), np.float64),
    }
    if config.real:  # which slots hold a pedestrian the robot sees
        fields["mask"] = spaces.MultiBinary(config.num_humans)
    return spaces.Dict(fields)


def _infos(events: StepEvents, sim: CrowdSim) -> dict[str, np.ndarray]:
    return {
        "collision": events.collision,
        "success": events.success,
        "timeout": events.timeout,
        "discomfort": events.discomfort,
        "min_separation": events.min_separation,
        "time": sim.time,  # a new array on every read
    }


class _BatchStepper:
    """The shared part: actions -> velocities -> sim step -> rewards."""

    def __init__(self, config: EnvConfig, reward_config: RewardConfig, batch: int) -> None:
        self.config, self.reward_config = config, reward_config
        self.sim = simulator(config, batch)

    def step(self, actions: np.ndarray | int) -> tuple[np.ndarray, StepEvents]:
        """One step; ``actions`` is ``(B,)`` indices, or one checked ``int`` at batch 1."""
        c = self.config
        # CrowdSim.step puts its results in new arrays, so these stay the states before the step
        before_robot, before_humans = self.sim.robot, self.sim.humans
        seen = getattr(self.sim, "mask", None)  # a real crowd: the slots the robot saw
        if type(actions) is int and c.kinematics == "holonomic":
            velocity, theta = holonomic_action(actions, self.sim.robot[:, 8], c.v_pref)
        else:
            theta_now = self.sim.robot[:, 8]
            velocity, theta = action_velocities(np.asarray(actions), theta_now, c.v_pref, c.kinematics)
        events = self.sim.step(velocity, theta)
        rewards = reward_fn(
            self.reward_config,
            before_robot,
            before_humans,
            self.sim.robot,
            self.sim.humans,
            events,
            c.time_step,
            mask=seen,
            validate=False,
        )  # the sim's own
        return np.asarray(rewards, dtype=np.float64), events


class CrowdNavEnv(gym.Env):
    """One crowd-navigation episode as a ``gymnasium.Env``."""

    metadata = {"render_modes": []}

    def __init__(self, config: EnvConfig | None = None, reward_config: RewardConfig | None = None):
        self.config = config or EnvConfig()
        self._stepper = _BatchStepper(self.config, reward_config or RewardConfig(), 1)
        self.observation_space = _observation_space(self.config)
        self.action_space = spaces.Discrete(NUM_ACTIONS)

    @property
    def sim(self) -> CrowdSim | RealCrowdSim:
        """The underlying one-episode simulator (``CrowdSim``, or ``RealCrowdSim`` for a real scene)."""
        return self._stepper.sim

    def _obs(self) -> dict[str, np.ndarray]:
        obs = {"robot": self.sim.robot[0].copy(), "humans": self.sim.humans[0].copy()}
        if self.config.real:
            obs["mask"] = self.sim.mask[0].astype(np.int8)
        return obs

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start an episode; its crowd is drawn from ``self.np_random`` (seeded by ``seed``)."""
        super().reset(seed=seed)
        episode_seed = int(self.np_random.integers(0, 2**31 - 1))
        self.sim.reset([episode_seed])
        return self._obs(), {"episode_seed": episode_seed}

    def step(self, action: int):
        """Apply one of the 81 actions for one time step."""
        if self.sim.done[0]:
            raise RuntimeError("step() called after the episode ended; call reset() first")
        if not (type(action) is int and 0 <= action < NUM_ACTIONS) and not self.action_space.contains(action):
            raise ValueError(f"action={action!r}; allowed: integers in [0, {NUM_ACTIONS})")
        rewards, events = self._stepper.step(int(action))
        info = {
            "collision": bool(events.collision[0]),
            "success": bool(events.success[0]),
            "timeout": bool(events.timeout[0]),
            "discomfort": bool(events.discomfort[0]),
            "min_separation": float(events.min_separation[0]),
            "time": float(self.sim.steps[0]) * self.config.time_step,  # the value of sim.time[0]
        }
        terminated = bool(events.collision[0] or events.success[0])
        return self._obs(), float(rewards[0]), terminated, bool(events.timeout[0]), info


class CrowdNavVectorEnv(VectorEnv):
    """``num_envs`` episodes stepped as one batch, with gymnasium's NEXT_STEP autoreset."""

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self, num_envs: int, config: EnvConfig | None = None, reward_config: RewardConfig | None = None
    ):
        if not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs={num_envs!r}; must be an int >= 1")
        self.num_envs = int(num_envs)
        self.config = config or EnvConfig()
        self._stepper = _BatchStepper(self.config, reward_config or RewardConfig(), self.num_envs)
        self.single_observation_space = _observation_space(self.config)
        self.single_action_space = spaces.Discrete(NUM_ACTIONS)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._needs_reset = np.zeros(self.num_envs, dtype=bool)
        self._seed_rng = np.random.default_rng()

    @property
    def sim(self) -> CrowdSim | RealCrowdSim:
        """The underlying batched simulator (``CrowdSim``, or ``RealCrowdSim`` for a real scene)."""
        return self._stepper.sim

    def _obs(self) -> dict[str, np.ndarray]:
        obs = {"robot": self.sim.robot.copy(), "humans": self.sim.humans.copy()}
        if self.config.real:
            obs["mask"] = self.sim.mask.astype(np.int8)
        return obs

    def _new_seeds(self, count: int) -> np.ndarray:
        return self._seed_rng.integers(0, 2**31 - 1, size=count)

    def reset(self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None):
        """Reset every episode; ``seed`` (int) makes the whole sequence of crowds reproducible."""
        if isinstance(seed, (list, tuple)):
            self._seed_rng = np.random.default_rng(seed[0])
        elif seed is not None:
            self._seed_rng = np.random.default_rng(seed)
        seeds = self._new_seeds(self.num_envs)
        self.sim.reset(seeds)
        self._needs_reset[:] = False
        return self._obs(), {"episode_seed": seeds}

    def step(self, actions: np.ndarray):
        """Step every episode; those that ended on the previous step restart instead."""
        actions = np.asarray(actions)
        if actions.shape != (self.num_envs,):
            raise ValueError(f"actions have shape {actions.shape}; expected ({self.num_envs},)")
        restart = np.nonzero(self._needs_reset)[0]
        if len(restart):
            self.sim.reset(self._new_seeds(len(restart)), restart)
            # NEXT_STEP: a restarted episode returns its first observation and does not move yet;
            # the simulator freezes episodes marked done, so mark them for this one step.
            self.sim.done[restart] = True
        rewards, events = self._stepper.step(actions)
        self.sim.done[restart] = False
        rewards[restart] = 0.0
        terminated = events.collision | events.success
        truncated = events.timeout.copy()
        self._needs_reset = terminated | truncated
        return self._obs(), rewards, terminated, truncated, _infos(events, self.sim)
