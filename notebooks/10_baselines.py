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
# # 10 · The baselines: six ways to read a crowd
#
# **What you will learn:** the six methods the paper compares with: each one's network, reward and way of acting, on the same test crowd. **Needs:** lesson 09. **Time:** about 20 minutes.
#
# The paper compares MIBE-DRL with one model-driven method and five learned ones. All of them see the
# same robot-centric state (notebook 07) and choose among the same 81 actions; they differ in three
# places, the same three where MIBE-DRL adds its inductive biases:
#
# | method | how it reads the crowd (network) | what it is rewarded for | how it acts |
# |---|---|---|---|
# | ORCA | no learning: velocity obstacles, linear program (notebook 01) | - | the ORCA velocity |
# | CADRL | MLP on the robot and *one* human at a time, worst case over humans | CrowdNav: success 1, collision -0.25, discomfort | one-step lookahead on $V$ |
# | LSTM-RL | LSTM over the humans sorted by distance (far to near) | CrowdNav | one-step lookahead on $V$ |
# | SARL | each human's pairwise feature judged against the crowd's mean, attention pooling | CrowdNav | one-step lookahead on $V$ |
# | RGL | graph convolution over a learned relation matrix of robot and humans | CrowdNav | $Q$ + tree search, $w=2$, $d=2$ |
# | SG-DQN | two-layer graph attention with residuals, dueling $Q$ head | SG-D3QN: success 0.25, progress, discomfort | $Q$ + tree search, $w=10$, $d=2$ |
# | MIBE-DRL | APG + GRU + GAT (multi-interaction) | eq. 24: APF direction + position | $Q$ + tree search, $w=2$, $d=5$ |
#
# **One-step lookahead** (CrowdNav): for each action, propagate the robot and the humans (at their
# current velocity) one step, and take $\arg\max_a\, r(s, a) + \bar\gamma V(s')$. **Q + tree search**
# (RGL, SG-DQN, MIBE-DRL): the network scores all 81 actions at once, and the top $w$ are expanded
# $d - 1$ levels deep with a learned crowd model (eq. 25, notebook 08).

# %%
# %matplotlib inline
import matplotlib.pyplot as plt
import torch

from mibe_lab import settings
from mibe_lab.config import scenario_config
from mibe_lab.evaluate import run_case
from mibe_lab.naming import checkpoint_path
from mibe_lab.policies import METHODS, make_policy
from mibe_lab.results.files import read_table
from mibe_lab.viz.notebook import compact_figures
from mibe_lab.viz.trajectories import episode_case, plot_comparison

compact_figures()  # small inline PNGs: an 80-dpi, 256-colour palette

torch.set_num_threads(1)
config = scenario_config("general_dense")
print("fast mode:", settings.FAST)

# %% [markdown]
# ## The trained policies
# Each learned baseline from its shipped checkpoint (`data/checkpoints/general_dense/<method>.pt`),
# with its network's size.

# %%
# NBVAL_CHECK_OUTPUT
policies = {}
for method in METHODS:
    path = checkpoint_path("general_dense", method)
    if method == "orca":
        policies[method] = make_policy("orca", config)
        print(f"{method:8s} model-driven, no parameters")
    elif path.exists():
        policies[method] = make_policy(method, config, checkpoint=path)
        net = policies[method].net
        size = sum(p.numel() for p in net.parameters())
        print(f"{method:8s} {type(net).__name__:7s} {net.kind:5s} network, {size:7,d} parameters")
    else:
        print(f"{method:8s} not shipped ({path.name})")

# %% [markdown]
# ## The same crowd, seven robots
# Test case 0 of the general dense scene (the case of Fig. 7), each method driving the robot from
# (0, -4) to the star. Numbers along the paths are times in seconds; squares mark where a human
# reached a goal and turned to a new one.

# %%
cases = {}
for method, policy in policies.items():
    records = run_case(policy, config, 0)
    cases[f"{method} ({records.outcome[0]})"] = episode_case(records, 0)
fig = plot_comparison(cases, ncols=4, dt=config.time_step)
plt.show()

# %% [markdown]
# What to look for: ORCA assumes the humans will share the avoidance, but these humans do not see the
# robot, so it keeps cutting close; the learned policies give way earlier. The value methods (CADRL,
# LSTM-RL, SARL) plan one step with the humans' current velocities; the Q methods weigh every action
# in one call and look $d - 1$ steps further with a learned crowd model.
#
# ## How they score over 500 test crowds
# The shipped Table 1 (`data/results/table1_general_dense.csv`, written by `make reproduce`), drawn
# as bars with 95% intervals.

# %%
from mibe_lab.viz.results_plot import plot_metric_bars

table = read_table("table1_general_dense")
plot_metric_bars(table, title="general dense, 500 test episodes")


def overlaps(a, b):
    return a[0] <= b[1] and b[0] <= a[1]


learned = {m: row for m, row in table.items() if m != "orca"}
for key, label, pick in (("success_rate", "success", max), ("nav_time", "navigation time", min)):
    best = pick(learned, key=lambda m: learned[m][key])
    tied = [m for m in learned if m != best and overlaps(learned[m][f"{key}_ci"], learned[best][f"{key}_ci"])]
    print(f"best {label}: {best}; intervals overlapping it: {', '.join(tied) or 'none'}")

# %% [markdown]
# Reading the bars: seed 0 of each method on the same crowds. The two lines under the chart name
# the best learned method on success and on time, and which others' intervals overlap it: those
# the chart cannot rank against it. Notebook 11 asks what survives three seeds and the paired test.

# %% [markdown]
# ## Summary
# * The baselines span the three axes MIBE-DRL improves: **network** (one human at a time, a
#   sequence, attention, a graph), **reward** (CrowdNav's sparse one, SG-D3QN's with progress) and
#   **action** (one-step lookahead or Q with shallow tree search).
# * They share everything else with MIBE-DRL here: simulator, actions, training loop, the same
#   10,000 training episodes and update ratio per run, test crowds, so the tables compare the
#   methods and not their code bases.

# %% [markdown]
# ## Exercises
# 1. **One-step lookahead.** Write `lookahead_action(reward, next_value, terminal, gamma_bar)`: the
#    index of the action with the largest $r(s, a) + \bar\gamma V(s'_a)$ over the 81 propagated
#    states, with no future for an action that ends the episode (a collision or the goal).
#    `check_lookahead_action` checks it.
# 2. Swap the scene: `scenario_config("dense")` with the dense checkpoints: which baseline degrades
#    most with 10 humans?

# %%
from mibe_lab.exercises import check_lookahead_action, solutions


def lookahead_action(reward, next_value, terminal, gamma_bar):
    raise NotImplementedError  # your code here


passed = check_lookahead_action(lookahead_action)

# %% [markdown]
# ### Solution
# A worked answer is `mibe_lab.exercises.solutions.lookahead_action`; the hidden cell below checks it with the same checker.

# %% jupyter={"source_hidden": true}
# NBVAL_CHECK_OUTPUT
assert check_lookahead_action(solutions.lookahead_action)
