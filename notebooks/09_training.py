# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#       jupytext_version: 1.19.8
#   kernelspec:
#     display_name: Python 3 (ipykernel)
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 09 · Training: one DQN loop for every learned method
#
# **What you will learn:** the DQN loop every learned method trains with, a short live run, interrupting and resuming, and the shipped learning curves. **Needs:** lessons 07-08. **Time:** about 25 minutes.
#
# Notebooks 02-08 built MIBE-DRL's pieces; this one trains them. Every learned method (CADRL,
# LSTM-RL, SARL, RGL, SG-DQN, MIBE-DRL) goes through the same loop in `mibe_lab.train.trainer`:
#
# 1. **Collect.** `num_envs = 16` episodes run side by side in one batched simulator; the policy acts
#    for all of them in one network call, epsilon-greedy with $\epsilon$ falling linearly from 0.5 to
#    0.1 over 4000 episodes (the CrowdNav family's schedule).
# 2. **Store.** Each step goes into the replay buffer as a *window*: the last 4 states plus the next
#    one, so that recurrent networks (MIBE's GRU, eq. 7-8) train on sequences. The policy acts with
#    the same memory it trains on (`TrainConfig.memory = "window"`): at every step the GRU reads the
#    last 4 states from zero, in collection, validation and test alike.
# 3. **Learn.** Two gradient steps per batched step, each on a minibatch of 100 (one update per 8
#    transitions, the same for every method: `updates_per_step` over `num_envs`; the recipe study
#    below chose 2). Value networks (CADRL,
#    LSTM-RL, SARL) regress $V(s) \leftarrow r + \bar\gamma V_{target}(s')$; Q networks (RGL, SG-DQN,
#    MIBE) use **double-DQN** targets (below) $Q(s,a) \leftarrow r + \bar\gamma\, Q_{target}(s', \arg\max_{a'}
#    Q(s', a'))$, with the discount of eq. 4, $\bar\gamma = \gamma^{\Delta t \cdot v_{pref}}$,
#    $\gamma = 0.9$. The state predictor (the environment model of the tree search, eq. 25) learns
#    from the same transitions.
# 4. **Validate and checkpoint.** Every 500 episodes, 100 fixed validation crowds (never the test
#    crowds), acting exactly as at test time (with its tree search); the best validation success is
#    kept as `best.pt`, ties going to the shorter validation navigation time
#    (`TrainConfig.checkpoint_select`), and `last.pt` every 200 episodes lets an
#    interrupted run resume where it stopped.
#
# **Double DQN** (van Hasselt, Guez and Silver, 2016). The plain DQN target
# $r + \bar\gamma \max_{a'} Q_{target}(s', a')$ uses the same noisy estimates to *choose* the next action
# and to *value* it; the max of noisy values is biased upwards, and the bias compounds through
# bootstrapping. Double DQN chooses with the online network and values with the target network (a
# copy updated less often), $y = r + \bar\gamma\, Q_{target}\big(s', \arg\max_{a'} Q_{online}(s', a')\big)$,
# with no future after a terminal step: an action whose value is overestimated by one network is
# rarely overestimated by the other.
#
# The methods differ only in their network, their reward and how they act (`mibe_lab.train.methods`).
#
# **The protocol.** Every method gets the same experience: 10,000 episodes (the CrowdNav family's
# number), not a wall-time budget, and the same update ratio; each plans as its authors publish it.
# Training, validation and test crowds come from disjoint seed ranges, whatever seed is passed
# (`ExperimentConfig` accepts root seeds 0-9 only).

# %%
# %matplotlib inline
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import torch

from mibe_lab import settings
from mibe_lab.naming import shipped_names
from mibe_lab.results.training_logs import training_log, training_summary
from mibe_lab.train import methods
from mibe_lab.train.methods import LEARNED_METHODS, default_config
from mibe_lab.train.trainer import Trainer
from mibe_lab.viz.curves import plot_learning_curve, plot_logs
from mibe_lab.viz.notebook import compact_figures

compact_figures()  # small inline PNGs: an 80-dpi, 256-colour palette

torch.set_num_threads(1)  # small networks: one thread is fastest
print("fast mode:", settings.FAST)

# %% [markdown]
# ## Each method's recipe
# `default_config(method, scene)` is the published recipe as an `ExperimentConfig`: the reward the
# method's authors used, whether it imitates ORCA first, and how it acts at test time.

# %%
# NBVAL_CHECK_OUTPUT
print(f"{'method':8s} {'reward':13s} {'imitation':9s} {'acts by':28s} {'lr':6s} gamma")
for method in LEARNED_METHODS:
    c = default_config(method, "general_dense")
    acts = (f"tree search w={c.plan.width} d={c.plan.depth}" if method in methods.Q_METHODS
            else "one-step lookahead on V")
    print(f"{method:8s} {c.reward.kind:13s} {str(methods.uses_imitation(method)):9s} {acts:28s} "
          f"{c.train.lr:<6g} {c.train.gamma}")

# %% [markdown]
# ## A short live run
# MIBE-DRL on the general dense scene for a few hundred episodes (a few dozen in fast mode), into a
# temporary run folder. Watch the loss fall and the first validations; the shipped models below trained
# for thousands of episodes. The per-step timings depend on the machine.

# %%
run = Path(tempfile.mkdtemp()) / "mibe_live"
budget = settings.fast_or(320, 24)
small = dict(episodes=budget, eval_interval=settings.fast_or(80, 12), val_episodes=settings.fast_or(50, 5),
             checkpoint_interval=settings.fast_or(40, 6), warmup_transitions=settings.fast_or(1000, 64),
             batch_size=settings.fast_or(100, 16))
config = default_config("mibe", "general_dense", seed=0, **small)
trainer = Trainer(config, run, progress=False)
summary = trainer.train()
print({k: summary[k] for k in ("episodes", "env_steps", "updates", "best_val_success")})
print(f"wall time: {summary['wall_s']:.0f} s")

# %%
fig, ax = plt.subplots(figsize=(7, 3.5))
plot_learning_curve(run, ax=ax, window=settings.fast_or(50, 5))
ax.set_title(f"live MIBE-DRL run: {summary['episodes']} episodes")
plt.show()
print(sorted(p.name for p in run.iterdir()))

# %% [markdown]
# ## Interrupt and resume
# A run can stop at any time (`max_minutes`, Ctrl-C, a crash) without losing more than the episodes
# since its last checkpoint. `Trainer(..., resume=True)` restores the networks, optimisers, counters
# and random generators from `last.pt` and carries on; the logs continue where they stopped. Here the
# run above is extended by a quarter of its budget.

# %%
longer = default_config("mibe", "general_dense", seed=0, **{**small, "episodes": budget + budget // 4})
resumed = Trainer(longer, run, resume=True, progress=False)
print("resumed at episode", resumed.counters["episodes"])
after = resumed.train()
print("now at episode", after["episodes"], "| validations logged:",
      len((run / "val_log.csv").read_text().splitlines()) - 1)

# %% [markdown]
# The same works from the command line: `mibe-lab train --method mibe --scenario general_dense --out
# runs/mibe`, and after an interruption the same command with `--resume`.
# `mibe-lab reproduce --retrain` runs the equal-experience plan (`mibe_lab.train.plan.PLAN`: 6 methods
# and 3 ablation networks, 2 scenes, 3 seeds, 10,000 episodes each) two at a time and resumes every
# unfinished run when restarted.
#
# ## The shipped learning curves
# Every shipped checkpoint comes with its training and validation logs. Thin lines: success over the
# last 100 training episodes (with exploration); dots: validation success (greedy, 100 fixed crowds).

# %%
scenes = ("general_dense", "dense")
fig, axes = plt.subplots(2, len(LEARNED_METHODS), figsize=(3.2 * len(LEARNED_METHODS), 6), sharey=True,
                         layout="constrained")
for row, scene in zip(axes, scenes, strict=False):
    for ax, method in zip(row, LEARNED_METHODS, strict=False):
        train, val = training_log(scene, method, "train"), training_log(scene, method, "val")
        if train:
            plot_logs(train, val, ax)
            ax.get_legend().remove()
        ax.set_title(f"{scene}: {method}" + ("" if train else " (not shipped)"), fontsize=9)
axes[0, 0].legend(*axes[0, 0].get_legend_handles_labels(), fontsize=7, loc="lower right")
plt.show()

# %% [markdown]
# How long each method's seed-0 run trained, and where its best validation (the shipped weights)
# came. Wall times are for two runs side by side on a 2-core laptop CPU. Every run's budget, the
# other seeds and the ablation networks included, is in the seed tables
# ([`table1_seeds_general_dense.md`](../data/results/table1_seeds_general_dense.md),
# [`table2_seeds_dense.md`](../data/results/table2_seeds_dense.md)).

# %%
# NBVAL_CHECK_OUTPUT
print(f"{'scene':13s} {'checkpoint':20s} {'episodes':>8s} {'env steps':>9s} {'updates':>7s} {'wall':>6s}"
      f" {'best val':>8s} {'at ep.':>6s} {'at min':>6s}")
for scene in scenes:
    for name in [m for m in LEARNED_METHODS if m in shipped_names(scene)]:
        s = training_summary(scene, name)
        print(f"{scene:13s} {name:20s} {s['episodes']:8d} {s['env_steps']:9d} {s['updates']:7d} "
              f"{s['wall_min']:5.1f}m {s['best_val_success']:8.2f} {s['best_episode']:6d} {s['best_wall_min']:6.1f}")

# %% [markdown]
# ## Reading the curves
# * **Validation is noisy.** 100 episodes give a success rate to about $\pm 0.05$, and a greedy DQN
#   policy can change its mind between neighbouring evaluations; the 500-episode test tables
#   (notebook 11) are the numbers to read.
# * **Best, not last.** Several runs peak and then drift (MIBE-DRL's especially: it learns to dawdle
#   when the direction reward dominates the return, notebook 03). We ship the best validation
#   checkpoint, as the CrowdNav family does, and never look at the test crowds while training.
# * **Imitation helps the value methods start.** CADRL, LSTM-RL, SARL and RGL begin after imitating
#   2000 ORCA episodes, so their first validation is already far from zero.

# %% [markdown]
# ## Summary
# * One loop trains every learned method: batched collection with epsilon-greedy exploration, a replay
#   buffer of history windows, two gradient steps per batched step, validation on fixed crowds and
#   resumable checkpoints.
# * Q methods regress double-DQN targets with the discount of eq. 4; value methods regress $V$.
# * Every method gets the same experience (10,000 episodes); what is not pinned down by the paper
#   (memory, update ratio) was decided on validation crowds by the recipe study, and whether 10,000
#   episodes sufficed is checked on validation too: both are in the appendix, notebook 17.
# * Validation curves are noisy and some runs drift: the shipped weights are the best validation
#   checkpoint, and the test tables (notebook 11) are the numbers to read.
#
# ## Exercises
# 1. **The double-DQN target.** Write `double_dqn_target(reward, q_online_next, q_target_next,
#    terminal, gamma_bar)` for a minibatch: `reward`, `terminal` `(B,)`, the next states' Q values
#    `(B, A)` from both networks. `check_double_dqn_target` checks it against the formula above.
# 2. Train SG-DQN instead (`default_config("sg_dqn", ...)`) with the same small budget: does its
#    training success rise faster than MIBE-DRL's? Which of the three switches differ between them?
# 3. Set `epsilon_decay_episodes` to the live run's budget and compare the curves.

# %%
from mibe_lab.exercises import check_double_dqn_target, solutions


def double_dqn_target(reward, q_online_next, q_target_next, terminal, gamma_bar):
    raise NotImplementedError  # your code here


passed = check_double_dqn_target(double_dqn_target)

# %% [markdown]
# ### Solution
# A worked answer is `mibe_lab.exercises.solutions.double_dqn_target`; the hidden cell below checks it with the same checker (expand it once you have tried).

# %% jupyter={"source_hidden": true}
# NBVAL_CHECK_OUTPUT
assert check_double_dqn_target(solutions.double_dqn_target)
