"""Learned policies: one-step value lookahead (CADRL, LSTM-RL, SARL) and Q + tree search (RGL, SG-DQN, MIBE).

Both take world-frame NumPy states at the boundary, work in float32 torch inside and return
world-frame velocities ``(B, 2)``. ``decide`` returns the whole ``Decision`` (velocity, action index,
value and the frame the index is read in); after either, ``last_decision`` holds it (the trainer's
replay buffer stores its actions).
Exploration is epsilon-greedy from a ``numpy.random.Generator`` seeded once: with probability
``epsilon`` an action uniform over the 81.

* ``ValueLookaheadPolicy`` (CrowdNav): for every one of the 81 world-frame actions of
  ``mibe_lab.sim.actions`` move the robot, move the humans one step at their current velocity, score
  ``r + gamma_bar * V(s')`` with the environment's reward (just ``r`` when the step ends the
  episode) and take the best; its actions are world-frame indices, as the env takes them.
* ``QPlanningPolicy``: the eq. 25 tree search of ``mibe_lab.inductive_bias.tree_search`` over a Q
  network and a state predictor (plain argmax Q when planning is off or depth is 1);
  its actions are robot-centric indices, as the Q network outputs them. A recurrent network's
  hidden state follows each episode: ``act`` keeps the memory after the current state, ``reset``
  clears it at episode starts.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from mibe_lab.config import EnvConfig, PlanConfig, RewardConfig, discount_per_step
from mibe_lab.inductive_bias.rewards import reward
from mibe_lab.inductive_bias.tree_search import PlanResult, Predictor, decision_margin, plan
from mibe_lab.nets.base import featurize
from mibe_lab.policies.adapters import environment_reward_fn, network_q_fn
from mibe_lab.policies.base import Decision
from mibe_lab.policies.exploration import EpsilonGreedy, as_mask, net_device
from mibe_lab.sim.actions import NUM_ACTIONS, action_velocities, next_robot, robot_frame_velocities
from mibe_lab.sim.events import step_events
from mibe_lab.state import check_state, heading_wrap_margin


class ValueLookaheadPolicy(EpsilonGreedy):
    """CrowdNav's one-step lookahead over a state-value network (CADRL, LSTM-RL, SARL).

    Args:
        net: a value network (``kind == "value"``, non-recurrent).
        env_config: the scene (time step, v_pref, kinematics, discomfort distance).
        reward_config: the reward the environment pays (the lookahead scores with it).
        gamma: discount per second at v_pref 1 (TrainConfig.gamma, 0.9).
        epsilon: exploration rate.
        seed: seed of the exploration generator.
    """

    name = "value_lookahead"

    def __init__(
        self,
        net: Any,
        env_config: EnvConfig,
        reward_config: RewardConfig,
        *,
        gamma: float,
        epsilon: float = 0.0,
        seed: int = 0,
    ) -> None:
        if net.kind != "value" or net.recurrent:
            raise ValueError("ValueLookaheadPolicy needs a non-recurrent value network")
        super().__init__(epsilon, seed)
        self.net, self.env_config, self.reward_config = net, env_config, reward_config
        self.gamma_bar = discount_per_step(gamma, env_config)
        self.device = net_device(net)
        self._all_actions = torch.arange(NUM_ACTIONS, device=self.device)

    def reset(self, batch_size: int, indices: np.ndarray | None = None) -> None:
        """No per-episode memory."""

    @torch.inference_mode()
    def lookahead_values(
        self, robot: np.ndarray, humans: np.ndarray, mask: np.ndarray | None = None
    ) -> torch.Tensor:
        """``r + gamma_bar * V(s')`` of every world-frame action, ``(B, 81)`` (terminal: ``r``).

        ``mask`` ``(B, N)`` marks the humans present (None: all); the others are not seen.
        """
        check_state(robot, humans)
        m = as_mask(mask, humans, self.device)
        r = torch.as_tensor(robot, dtype=torch.float32, device=self.device)
        h = torch.as_tensor(humans, dtype=torch.float32, device=self.device)
        if m is not None and getattr(self.net, "needs_a_human", False):
            h, m = self._out_of_reach(r, h, m)
        b = h.shape[0]
        next_h = h.clone()
        next_h[..., :2] += h[..., 2:4] * self.env_config.time_step  # constant velocity
        rows = b * NUM_ACTIONS
        rep_r = r.repeat_interleave(NUM_ACTIONS, 0)
        rep_h = h.repeat_interleave(NUM_ACTIONS, 0)
        rep_next_h = next_h.repeat_interleave(NUM_ACTIONS, 0)
        rep_m = None if m is None else m.repeat_interleave(NUM_ACTIONS, 0)
        c = self.env_config
        next_r = next_robot(
            r[:, None],
            self._all_actions,
            c.time_step,
            kinematics=c.kinematics,
            v_pref=c.v_pref,
            wrap_theta=False,
        ).reshape(rows, -1)
        events = step_events(rep_r, rep_h, next_r, rep_next_h, d_safe=self.env_config.d_safe, mask=rep_m)
        rew = reward(
            self.reward_config,
            rep_r,
            rep_h,
            next_r,
            rep_next_h,
            events,
            self.env_config.time_step,
            mask=rep_m,
            validate=False,
        )  # checked once above
        f = featurize(next_r, rep_next_h, rep_m)
        seen = None if f.mask is None else f.mask.unsqueeze(1)
        v = self.net.value(f.robot.unsqueeze(1), f.humans.unsqueeze(1), seen)[:, -1]
        terminal = events.collision | events.success
        self._wrap_margin = heading_wrap_margin(next_r).view(b, NUM_ACTIONS).min(1).values
        return (rew + self.gamma_bar * torch.where(terminal, 0.0, v)).view(b, NUM_ACTIONS)

    def _out_of_reach(self, robot: torch.Tensor, humans: torch.Tensor, mask: torch.Tensor) -> tuple:
        """A network that needs a human (CADRL) sees one where nobody is: standing, out of reach.

        It stands ``EnvConfig.sensing_range`` behind the robot (away from the goal), in slot 0: a
        pair that cannot interact within the lookahead, so that its value is the pair value of an
        empty scene's robot.
        """
        empty = ~mask.any(1)
        if not bool(empty.any()):
            return humans, mask
        humans, mask = humans.clone(), mask.clone()
        away = robot[empty, :2] - robot[empty, 5:7]
        away = away / away.norm(dim=-1, keepdim=True).clamp_min(1e-9)
        phantom = torch.zeros((int(empty.sum()), 5), dtype=humans.dtype, device=humans.device)
        phantom[:, :2] = robot[empty, :2] + self.env_config.sensing_range * away
        phantom[:, 4] = self.env_config.human_radius
        humans[empty, 0], mask[empty, 0] = phantom, True
        return humans, mask

    def decide(
        self,
        robot: np.ndarray,
        humans: np.ndarray,
        live: np.ndarray | None = None,
        mask: np.ndarray | None = None,
    ) -> Decision:
        """The best lookahead action (or a random one) of every live row (``mask``: humans present)."""
        if live is not None and not np.all(live):  # stateless: act on the live rows alone
            self.last_decision = self._on_live(self.decide, robot, humans, live, mask)
            return self.last_decision
        values = self.lookahead_values(robot, humans, mask)
        actions = self._explore(values.argmax(-1).cpu().numpy())
        value = (
            values.gather(1, torch.as_tensor(actions, device=self.device)[:, None]).squeeze(1).cpu().numpy()
        )
        c = self.env_config
        velocity, _ = action_velocities(actions, np.asarray(robot)[:, 8], c.v_pref, c.kinematics)
        margin = torch.minimum(decision_margin(values), self._wrap_margin.to(values.dtype)).cpu().numpy()
        self.last_decision = self._decision(velocity, actions, value, margin)
        return self.last_decision


class QPlanningPolicy(EpsilonGreedy):
    """Q network + eq. 25 tree search over a state predictor (RGL, SG-DQN, MIBE).

    Args:
        net: a Q network (``kind == "q"``; recurrent ones carry their hidden state per episode).
        predictor: environment model ``(B, N, 5) -> (B, N, 5)`` for the humans.
        env_config: the scene (time step, v_pref, discomfort distance; holonomic kinematics).
        reward_config: the reward the environment pays (the planner scores with it).
        plan_config: width, depth and the on/off switch of the planner.
        gamma: discount per second at v_pref 1 (TrainConfig.gamma, 0.9).
        epsilon: exploration rate.
        seed: seed of the exploration generator.
        blend: eq. 25 weights, ``paper`` or ``half`` (``tree_search.plan``).
        keep_tree: keep the search tree in ``last_plan.tree`` (for drawing; costs ~0.2 ms per act).
        memory: how a recurrent network's memory is formed. ``episode`` carries the hidden state
            through the whole episode; ``window`` recomputes it at every step from the last
            ``window - 1`` states (left-padded with the first one at an episode start), exactly the
            input the network was trained on (``train.replay``: windows of ``TrainConfig.history``
            states). Non-recurrent networks ignore it.
        window: states per window in ``window`` mode (TrainConfig.history, 4).
    """

    name = "q_planning"
    frame = "robot"
    MEMORIES = ("episode", "window")

    def __init__(
        self,
        net: Any,
        predictor: Predictor,
        env_config: EnvConfig,
        reward_config: RewardConfig,
        plan_config: PlanConfig,
        *,
        gamma: float,
        epsilon: float = 0.0,
        seed: int = 0,
        blend: str = "paper",
        keep_tree: bool = False,
        memory: str = "episode",
        window: int = 4,
    ) -> None:
        if memory not in self.MEMORIES:
            raise ValueError(f"memory={memory!r}; allowed: {self.MEMORIES}")
        if window < 1:
            raise ValueError(f"window={window!r}; must be >= 1")
        if env_config.kinematics != "holonomic":
            raise ValueError(
                "Q networks index holonomic robot-centric actions; "
                f"kinematics={env_config.kinematics!r} is not supported"
            )
        super().__init__(epsilon, seed)
        self.net, self.predictor = net, predictor
        self.env_config, self.plan_config, self.blend = env_config, plan_config, blend
        self.keep_tree = keep_tree
        self.q_fn = network_q_fn(net)
        self.reward_fn = environment_reward_fn(reward_config, env_config)
        self.gamma_bar = discount_per_step(gamma, env_config)
        self.device = net_device(net)
        self.hidden: torch.Tensor | None = None
        """Memory after the last state of each running episode, ``(B, N + 1, H)``; None = zeros."""
        self.memory = memory if getattr(net, "recurrent", False) else "episode"
        self.window = window
        self.past: tuple[np.ndarray, ...] | None = None
        """``window`` mode: the ``window - 1`` states before the current one, ``(B, W - 1, 9)`` and
        ``(B, W - 1, N, 5)``, with their masks ``(B, W - 1, N)``; rows of NaN mark an episode start
        (filled with its first state)."""
        self.last_plan: PlanResult | None = None

    def reset(self, batch_size: int, indices: np.ndarray | None = None) -> None:
        """Zero the hidden state of ``indices`` (all rows, and a new batch size, when None)."""
        if self.past is not None:
            if indices is None:
                self.past = None
            else:
                self.past = tuple(p.copy() for p in self.past)
                self.past[0][np.asarray(indices)] = np.nan
        if indices is None or self.hidden is None:
            if indices is None:
                self.hidden = None
            return
        self.hidden = self.hidden.clone()
        self.hidden[torch.as_tensor(np.asarray(indices), device=self.hidden.device)] = 0.0

    def decide(
        self,
        robot: np.ndarray,
        humans: np.ndarray,
        live: np.ndarray | None = None,
        mask: np.ndarray | None = None,
    ) -> Decision:
        """The planned action (or a random one) of every live row (``mask``: humans present).

        With ``live``, only running episodes are planned for; the others keep their memory.
        """
        if live is None or np.all(live):
            self.last_decision = self._decide(robot, humans, mask)
            return self.last_decision
        idx = np.nonzero(live)[0]
        full, full_past = self.hidden, self.past

        def on_rows(robot_rows: np.ndarray, human_rows: np.ndarray, _: None, mask_rows: Any) -> Decision:
            self.hidden = None if full is None else full[torch.as_tensor(idx)]
            self.past = None if full_past is None else tuple(p[idx] for p in full_past)
            return self._decide(robot_rows, human_rows, mask_rows)

        self.last_decision = self._on_live(on_rows, robot, humans, live, mask)
        if len(idx):
            new = self.hidden
            if new is not None:
                merged = new.new_zeros((len(robot), *new.shape[1:])) if full is None else full.clone()
                merged[torch.as_tensor(idx)] = new
                new = merged
            self.hidden = new
            if self.past is not None:
                merged_past = (
                    self._start_past(robot, humans)
                    if full_past is None
                    else tuple(p.copy() for p in full_past)
                )
                for whole, part in zip(merged_past, self.past, strict=True):
                    whole[idx] = part
                self.past = merged_past
        return self.last_decision

    def _start_past(self, robot: np.ndarray, humans: np.ndarray) -> tuple[np.ndarray, ...]:
        """An empty window (every row at an episode start) for this batch."""
        k = self.window - 1
        return (
            np.full((len(robot), k, robot.shape[-1]), np.nan),
            np.zeros((len(robot), k, *humans.shape[1:])),
            np.ones((len(robot), k, humans.shape[1]), dtype=bool),
        )

    def _window_memory(
        self, robot: np.ndarray, humans: np.ndarray, mask: np.ndarray | None
    ) -> torch.Tensor | None:
        """``window`` mode: the memory after the ``window - 1`` previous states; shifts the window.

        The window keeps each state's mask of present humans with it (all True without masks).
        """
        robot, humans = np.asarray(robot, dtype=float), np.asarray(humans, dtype=float)
        present = np.ones(humans.shape[:2], dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
        if self.past is None or len(self.past[0]) != len(robot):
            self.past = self._start_past(robot, humans)
        past_r, past_h, past_m = self.past
        start = np.isnan(past_r[:, 0, 0])  # episode start: pad with the current (first) state
        past_r[start], past_h[start] = robot[start, None], humans[start, None]
        past_m[start] = present[start, None]
        hidden = None
        if self.window > 1:
            b, k = past_r.shape[:2]
            f = featurize(
                torch.as_tensor(past_r.reshape(b * k, -1), dtype=torch.float32, device=self.device),
                torch.as_tensor(
                    past_h.reshape(b * k, *past_h.shape[2:]), dtype=torch.float32, device=self.device
                ),
                None if past_m.all() else past_m.reshape(b * k, -1),
            )
            seen = None if f.mask is None else f.mask.reshape(b, k, -1)
            with torch.inference_mode():
                hidden = self.net.memory_after(
                    f.robot.reshape(b, k, -1), f.humans.reshape(b, k, *f.humans.shape[1:]), seen
                )
            self.past = (
                np.concatenate([past_r[:, 1:], robot[:, None]], 1),
                np.concatenate([past_h[:, 1:], humans[:, None]], 1),
                np.concatenate([past_m[:, 1:], present[:, None]], 1),
            )
        return hidden

    def _decide(self, robot: np.ndarray, humans: np.ndarray, mask: np.ndarray | None = None) -> Decision:
        check_state(robot, humans)
        seen = as_mask(mask, humans, self.device)  # checked before the memory moves on
        if self.hidden is not None and self.hidden.shape[0] != robot.shape[0]:
            raise ValueError(
                f"batch of {robot.shape[0]} but hidden state for {self.hidden.shape[0]}; "
                "call reset(batch_size) first"
            )
        r = torch.as_tensor(robot, dtype=torch.float32, device=self.device)
        h = torch.as_tensor(humans, dtype=torch.float32, device=self.device)
        c = self.plan_config
        depth = c.depth if c.enabled else 1
        wrap = np.inf
        if self.memory == "window" and self.past is not None and len(self.past[0]) == len(robot):
            wrap = np.fmin.reduce(heading_wrap_margin(self.past[0]), axis=1, initial=np.inf)  # the memory's
        hidden = self._window_memory(robot, humans, mask) if self.memory == "window" else self.hidden
        result = plan(
            self.q_fn,
            self.predictor,
            self.reward_fn,
            r,
            h,
            width=c.width,
            depth=depth,
            gamma_bar=self.gamma_bar,
            mask=seen,
            hidden=hidden,
            dt=self.env_config.time_step,
            blend=self.blend,
            keep_tree=self.keep_tree,
        )
        self.last_plan = result
        self.hidden = None if self.memory == "window" else result.hidden_after_root
        actions = self._explore(result.action.cpu().numpy())
        value = (
            result.q.gather(1, torch.as_tensor(actions, device=self.device)[:, None]).squeeze(1).cpu().numpy()
        )
        velocity = robot_frame_velocities(actions, np.asarray(robot, dtype=float), v_pref=None)
        return self._decision(velocity, actions, value, np.fmin(result.margin.cpu().numpy(), wrap))
