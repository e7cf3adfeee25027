"""DQN training of every learned method, batched, checkpointed and resumable.

One loop serves all methods. ``num_envs`` episodes run side by side in one ``CrowdSim``; the policy
acts for all of them in one network call; each batched step stores its transitions (with history
windows) and performs ``updates_per_step`` gradient updates:

* value networks (CADRL, LSTM-RL, SARL) act by one-step lookahead (CrowdNav);
* Q networks (RGL, SG-DQN, MIBE) act greedily on Q (tree search at validation and test); the state
  predictor (environment model for tree search) learns by MSE on the same transitions.

The losses are ``train.losses`` (TD regression, double DQN); the run folder's logs and the resume
rules are ``train.run_folder``. Exploration is epsilon-greedy, linear from ``epsilon_start`` to
``epsilon_end`` over ``epsilon_decay_episodes``.

A run folder holds ``config.json``, ``train_log.csv`` (one row per finished training episode),
``val_log.csv``, ``last.pt`` (every ``checkpoint_interval`` episodes, for ``--resume``), ``best.pt``
(best validation success, ties to the shorter validation time: ``TrainConfig.checkpoint_select``);
``mibe-lab train`` then draws ``learning_curve.png`` from the logs
(``viz.curves``; training itself draws nothing). Resuming restores networks, optimizers,
counters and RNG states; the replay buffer is refilled from scratch (it is not saved: 100k windows
would make checkpoints large), which costs ``warmup_transitions`` steps without updates.
"""

from __future__ import annotations

import copy
import json
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from mibe_lab import settings
from mibe_lab.checkpoint import (
    CheckpointError,
    checkpoint_config,
    git_commit,
    improves,
    load_checkpoint,
    load_state,
    save_checkpoint,
)
from mibe_lab.config import ExperimentConfig, PlanConfig
from mibe_lab.evaluate import PHASE_SEEDS, SEED_STRIDE, compute_metrics, run_episodes
from mibe_lab.nets import make_network
from mibe_lab.nets.state_predictor import StatePredictor
from mibe_lab.policies.learned import QPlanningPolicy, ValueLookaheadPolicy
from mibe_lab.rollout import rollout
from mibe_lab.sim.crowd import CrowdSim
from mibe_lab.train.imitation import DEMO_SEED_OFFSET, warm_start
from mibe_lab.train.losses import predictor_loss, td_loss
from mibe_lab.train.methods import uses_imitation
from mibe_lab.train.replay import Batch, HistoryTracker, ReplayBuffer
from mibe_lab.train.run_folder import (
    RESUMABLE_CHANGES,
    TRAIN_FIELDS,
    VAL_FIELDS,
    append_row,
    package_version,
    read_rows,
    resumed_config,
    truncate_log,
)

__all__ = ["RESUMABLE_CHANGES", "TRAIN_FIELDS", "VAL_FIELDS", "Trainer", "resumed_config", "seed_everything"]


def seed_everything(seed: int) -> None:
    """Seed torch's global generator (networks' initial weights); numpy uses explicit Generators."""
    torch.manual_seed(seed)
    torch.set_num_threads(settings.TORCH_THREADS)


class Trainer:
    """Train one method into ``out``; ``resume=True`` continues from ``out/last.pt``.

    A resumed run keeps its stored config; only ``config``'s budget (``RESUMABLE_CHANGES``: episodes,
    max_minutes, num_envs) replaces the stored one, so a run can be extended.
    """

    def __init__(
        self, config: ExperimentConfig, out: str | Path, *, resume: bool = False, progress: bool = True
    ) -> None:
        self.out = Path(out)
        if resume:
            data = load_checkpoint(self.out / "last.pt", method=config.method)
            config = resumed_config(checkpoint_config(data), config)
        elif (self.out / "last.pt").exists():
            raise ValueError(
                f"{self.out} already holds a run; pass resume=True (--resume) to continue "
                "it or choose another --out"
            )
        else:  # logs without a checkpoint: a run stopped before its first last.pt starts over
            for name in ("train_log.csv", "val_log.csv"):
                (self.out / name).unlink(missing_ok=True)
        self.config, self.progress = config, progress
        env, train = config.env, config.train
        seed_everything(config.seed)
        self.gamma_bar = config.gamma_bar
        self.net = make_network(config.method, config.net)
        self.target = copy.deepcopy(self.net)
        self.optimizer = torch.optim.Adam(self.net.parameters(), lr=train.lr)
        self.is_q = self.net.kind == "q"
        self.predictor = StatePredictor(dt=env.time_step) if self.is_q else None
        self.predictor_optimizer = (
            torch.optim.Adam(self.predictor.parameters(), lr=train.predictor_lr)
            if self.predictor is not None
            else None
        )
        self.history = train.history if self.net.recurrent else 1
        self.replay = ReplayBuffer(train.replay_size, env.num_humans, self.history)
        self.rng = np.random.default_rng(config.seed)
        self.counters = {
            "episodes": 0,
            "env_steps": 0,
            "updates": 0,
            "next_seed": 0,
            "imitation_done": 0,
            "wall_s": 0.0,
        }
        self.best_val = -1.0
        self.best_time = float("inf")
        """Mean validation navigation time of ``best.pt`` (s; inf before any success)."""
        self._last_val: tuple[tuple[int, int], dict[str, Any]] | None = None
        self.policy = self._make_policy(train_plan=train.plan_while_training, seed=config.seed)
        if resume:
            self._restore(data)

    # ----------------------------------------------------------------------------- policies
    def _make_policy(self, *, train_plan: bool, seed: int, epsilon: float = 0.0):
        c = self.config
        if not self.is_q:
            return ValueLookaheadPolicy(
                self.net, c.env, c.reward, gamma=c.train.gamma, epsilon=epsilon, seed=seed
            )
        plan = c.plan if train_plan else PlanConfig(enabled=False, width=1, depth=1)
        # collection, validation and test share one memory (TrainConfig.memory): with ``window`` the
        # network acts on exactly the windows it is trained on
        return QPlanningPolicy(
            self.net,
            self.predictor,
            c.env,
            c.reward,
            plan,
            gamma=c.train.gamma,
            epsilon=epsilon,
            seed=seed,
            memory=c.train.memory,
            window=c.train.history,
        )

    def epsilon(self) -> float:
        """Exploration rate at the current episode count."""
        t = self.config.train
        frac = min(1.0, self.counters["episodes"] / max(1, t.epsilon_decay_episodes))
        return t.epsilon_start + (t.epsilon_end - t.epsilon_start) * frac

    # ----------------------------------------------------------------------------- losses
    def td_loss(self, batch: Batch) -> torch.Tensor:
        """The DQN / value TD loss of one minibatch (``losses.td_loss``)."""
        return td_loss(self.net, self.target, batch, self.gamma_bar, self.config.train.loss)

    def predictor_loss(self, batch: Batch) -> torch.Tensor:
        """MSE of the state predictor on the last transition of each window."""
        return predictor_loss(self.predictor, batch)

    def update(self) -> float:
        """One gradient step (and one predictor step); returns the TD loss."""
        t = self.config.train
        batch = self.replay.sample(t.batch_size, self.rng)
        loss = self.td_loss(batch)
        self.optimizer.zero_grad()
        loss.backward()
        self.optimizer.step()
        if self.predictor is not None:
            p_loss = self.predictor_loss(batch)
            self.predictor_optimizer.zero_grad()
            p_loss.backward()
            self.predictor_optimizer.step()
        self.counters["updates"] += 1
        if self.counters["updates"] % t.target_update == 0:
            self.target.load_state_dict(self.net.state_dict())
        return float(loss.detach())

    # ----------------------------------------------------------------------------- imitation
    def imitate(self) -> dict[str, float]:
        """Imitation warm start (``train.imitation.warm_start``)."""
        return warm_start(self)

    # ----------------------------------------------------------------------------- training
    def _new_seeds(self, count: int) -> np.ndarray:
        """The next ``count`` training crowds of this run's stream (never validation or test ones)."""
        first = self.counters["next_seed"]
        if first + count > DEMO_SEED_OFFSET:
            raise ValueError(
                f"training crowd {first + count} of seed {self.config.seed} would reach the "
                f"imitation crowds; at most {DEMO_SEED_OFFSET} training episodes per run"
            )
        base = PHASE_SEEDS["train"] + self.config.seed * SEED_STRIDE + first
        self.counters["next_seed"] += count
        return np.arange(base, base + count)

    def train(self) -> dict[str, Any]:
        """Run until ``train.episodes`` episodes (or ``max_minutes``); returns a summary."""
        from tqdm.auto import tqdm

        c, t = self.config, self.config.train
        self.out.mkdir(parents=True, exist_ok=True)
        if self.counters["episodes"] == 0 and not (self.out / "config.json").exists():
            (self.out / "config.json").write_text(
                json.dumps(
                    {**c.to_dict(), "git_commit": git_commit(), "package_version": package_version()},
                    indent=2,
                )
            )
        start_wall = time.perf_counter() - self.counters["wall_s"]
        if uses_imitation(c.method) and not self.counters["imitation_done"] and t.imitation_episodes > 0:
            info = self.imitate()
            print(f"imitation: {info}")
        n_env = min(t.num_envs, max(1, t.episodes - self.counters["episodes"]))
        sim = CrowdSim(c.env, n_env)
        sim.reset(self._new_seeds(n_env))
        tracker = HistoryTracker(n_env, c.env.num_humans, self.history)
        tracker.reset(np.arange(n_env), sim.robot, sim.humans)
        self.policy.reset(n_env)
        ep_return = np.zeros(n_env)
        recent: list[float] = []
        losses: list[float] = []
        bar = tqdm(
            total=t.episodes,
            initial=self.counters["episodes"],
            disable=not self.progress,
            desc=f"{c.method}",
            unit="ep",
            dynamic_ncols=True,
        )
        update_credit = 0.0
        next_ckpt = (self.counters["episodes"] // t.checkpoint_interval + 1) * t.checkpoint_interval
        next_eval = (self.counters["episodes"] // t.eval_interval + 1) * t.eval_interval
        stopped_by_time = False
        self.policy.epsilon = self.epsilon()
        # finished episodes restart at once (below), so every episode of the batch is always live
        steps = rollout(sim, self.policy, c.reward, until_done=False)
        for step in steps if self.counters["episodes"] < t.episodes else ():
            events, rewards = step.events, step.reward
            actions = self.policy.last_decision.action
            robot_w, humans_w = tracker.windows(sim.robot, sim.humans)
            terminal = events.collision | events.success
            self.replay.add(robot_w, humans_w, actions, rewards, terminal)
            ep_return += rewards
            self.counters["env_steps"] += n_env
            tracker.push(sim.robot, sim.humans, np.arange(n_env))
            if len(self.replay) >= t.warmup_transitions:
                update_credit += t.updates_per_step
                while update_credit >= 1:
                    losses.append(self.update())
                    update_credit -= 1
            ended = np.nonzero(events.done)[0]
            for i in ended:
                outcome = (
                    "success" if events.success[i] else "collision" if events.collision[i] else "timeout"
                )
                self.counters["episodes"] += 1
                recent = (recent + [outcome == "success"])[-100:]
                self._log(
                    "train_log.csv",
                    TRAIN_FIELDS,
                    {
                        "episode": self.counters["episodes"],
                        "env_steps": self.counters["env_steps"],
                        "updates": self.counters["updates"],
                        "outcome": outcome,
                        "time": float(sim.time[i]),
                        "return": float(ep_return[i]),
                        "loss": float(np.mean(losses[-50:])) if losses else float("nan"),
                        "epsilon": self.policy.epsilon,
                        "wall_s": time.perf_counter() - start_wall,
                    },
                )
                bar.update(1)
            if len(ended):
                bar.set_postfix(success=f"{np.mean(recent):.2f}", eps=f"{self.policy.epsilon:.2f}")
                sim.reset(self._new_seeds(len(ended)), ended)
                tracker.reset(ended, sim.robot, sim.humans)
                self.policy.reset(n_env, ended)
                ep_return[ended] = 0.0
            self.counters["wall_s"] = time.perf_counter() - start_wall
            if self.counters["episodes"] >= next_eval:
                self.validate()
                next_eval += t.eval_interval
            if self.counters["episodes"] >= next_ckpt:
                self.save("last.pt")
                next_ckpt += t.checkpoint_interval
            if t.max_minutes and self.counters["wall_s"] > 60 * t.max_minutes:
                stopped_by_time = True
                break
            if self.counters["episodes"] >= t.episodes:
                break
            self.policy.epsilon = self.epsilon()
        bar.close()
        point = (self.counters["episodes"], self.counters["updates"])
        # no second validation of the same weights when the run ended on a validation
        summary = self._last_val[1] if self._last_val and self._last_val[0] == point else self.validate()
        self.save("last.pt")
        return {
            **self.counters,
            "best_val_success": self.best_val,
            "final_val": summary,
            "stopped_by_time": stopped_by_time,
        }

    def greedy_policy(self):
        """The trained policy without exploration, acting as it is tested.

        With its tree search when ``TrainConfig.validate_with_planning``, else greedily on Q (a cheaper
        proxy).
        """
        return self._make_policy(train_plan=self.config.train.validate_with_planning, seed=self.config.seed)

    def validate(self) -> dict[str, Any]:
        """Success etc. over ``val_episodes`` fixed validation episodes; keeps ``best.pt``.

        ``best.pt`` follows ``TrainConfig.checkpoint_select``.
        """
        c = self.config
        records = run_episodes(self.greedy_policy(), c.env, c.train.val_episodes, phase="val", seed=c.seed)
        m = compute_metrics(records)
        row = {
            "episode": self.counters["episodes"],
            "env_steps": self.counters["env_steps"],
            "updates": self.counters["updates"],
            **{k: m[k] for k in VAL_FIELDS if k in m},
            "wall_s": self.counters["wall_s"],
        }
        self._log("val_log.csv", VAL_FIELDS, row)
        self._last_val = ((self.counters["episodes"], self.counters["updates"]), m)
        nav_time = float(m["nav_time"]) if np.isfinite(m["nav_time"]) else float("inf")
        if improves(m["success_rate"], nav_time, self.best_val, self.best_time, c.train.checkpoint_select):
            self.best_val, self.best_time = m["success_rate"], nav_time
            self.save("best.pt")
        return m

    # ----------------------------------------------------------------------------- persistence
    def state(self) -> dict[str, Any]:
        """Everything needed to resume (no replay buffer)."""
        payload: dict[str, Any] = {
            "config": self.config.to_json(),
            "method": self.config.method,
            "git_commit": git_commit(),
            "model": self.net.state_dict(),
            "target": self.target.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "counters": dict(self.counters),
            "best_val": self.best_val,
            "best_time": self.best_time,
            "torch_rng": torch.get_rng_state(),
            "numpy_rng": json.dumps(self.rng.bit_generator.state),
            "policy_rng": json.dumps(self.policy.rng_state()),
        }
        if self.predictor is not None:
            payload["predictor"] = self.predictor.state_dict()
            payload["predictor_optimizer"] = self.predictor_optimizer.state_dict()
        return payload

    def save(self, name: str) -> Path:
        """Atomically write a checkpoint into the run folder."""
        return save_checkpoint(self.out / name, self.state())

    def _restore(self, data: dict[str, Any]) -> None:
        path = self.out / "last.pt"
        load_state(self.net, data["model"], "model", path)
        load_state(self.target, data["target"], "target", path)
        try:
            self.optimizer.load_state_dict(data["optimizer"])
            if self.predictor is not None:
                load_state(self.predictor, data["predictor"], "predictor", path)
                self.predictor_optimizer.load_state_dict(data["predictor_optimizer"])
            self.counters.update(data["counters"])
            self.best_val = float(data["best_val"])
            self.best_time = float(data.get("best_time", float("inf")))  # older runs: first-best
            torch.set_rng_state(data["torch_rng"])
            self.rng.bit_generator.state = json.loads(data["numpy_rng"])
            self.policy.set_rng_state(json.loads(data["policy_rng"]))
        except (KeyError, ValueError, RuntimeError) as error:
            raise CheckpointError(f"cannot resume from {path}: {error}") from error
        for name, key in (("train_log.csv", "episodes"), ("val_log.csv", "episodes")):
            truncate_log(self.out / name, self.counters[key])
        rows = read_rows(self.out / "val_log.csv")
        if rows and (int(rows[-1]["episode"]), int(rows[-1]["updates"])) == (
            self.counters["episodes"],
            self.counters["updates"],
        ):
            # these weights were validated before the interruption: finishing needs no second run
            self._last_val = ((self.counters["episodes"], self.counters["updates"]), rows[-1])

    def _log(self, name: str, fields: tuple[str, ...], row: dict[str, Any]) -> None:
        append_row(self.out / name, fields, row)
