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
# # 07 · The multi-interaction network, assembled (Fig. 2a)
#
# **What you will learn:** how the grid, the memory and the attention assemble into MIBE-DRL's network, shape by shape, and what the trained one attends to. **Needs:** lessons 04-06. **Time:** about 35 minutes.
#
# Notebooks 04-06 built MIBE-DRL's three model priors one at a time. The paper's *multi-interaction
# network* (Fig. 2a) chains them and reads Q values off the robot's node:
#
# | stage | paper | what it adds |
# |---|---|---|
# | pedestrian interaction | eq. 5-6 | the APG $I_i^t$ of every human: $\tilde s_i^t = [s_i^t, I_i^t]$ |
# | temporal interaction | eq. 7-8 | a GRU memory per agent: $M_0^t = G(M_0^{t-1}, F(s_0^t))$, $M_i^t = G(M_i^{t-1}, F(\tilde s_i^t))$ |
# | spatial interaction | eq. 9-11 | graph attention between agents: $h_m^t = \sigma\big(\sum_n \chi_{m,n} W M_n^t\big)$ |
# | Q head | "estimating Q-values based on this feature response" | a dueling head on the robot's $h_0^t$: $Q = V + A - \overline{A}$ over the 81 actions |
#
# **The dueling head** (Wang et al., *Dueling network architectures for deep RL*, 2016) writes Q as
# a state value plus per-action advantages from two streams on the same features,
# $Q(s, a) = V(s) + A(s, a) - \frac{1}{|\mathcal A|}\sum_{a'} A(s, a')$. Subtracting the mean makes
# the split unique (else any constant could move between $V$ and $A$), so the mean of $Q$ over the
# 81 actions is $V$; and $V$ learns from every transition, whichever action was taken, which helps
# when many actions are nearly equally good (most of the 81, most of the time).
#
# The class is `mibe_lab.nets.MIBE`: it only wires `append_angular_grid`, `TemporalModule` and
# `GraphAttention` together. This notebook traces one forward pass stage by stage, counts the
# parameters, draws what a (trained, if shipped) network computes for one scene, and flips the
# ablation switch of the paper's Tables 3-4.

# %%
# %matplotlib inline
import matplotlib.pyplot as plt
import numpy as np
import torch

from mibe_lab import settings
from mibe_lab.config import NetConfig, PlanConfig, RewardConfig, TrainConfig, scenario_config
from mibe_lab.inductive_bias.angular_grid import angular_grid
from mibe_lab.naming import checkpoint_path
from mibe_lab.nets import MIBE, ConstantVelocityPredictor
from mibe_lab.nets.base import featurize
from mibe_lab.policies import make_policy
from mibe_lab.policies.learned import QPlanningPolicy
from mibe_lab.rollout import reference_scene
from mibe_lab.viz.attention_plot import plot_attention
from mibe_lab.viz.notebook import compact_figures
from mibe_lab.viz.q_plot import plot_q_polar
from mibe_lab.viz.tree_plot import action_label

compact_figures()  # small inline PNGs: an 80-dpi, 256-colour palette

torch.set_num_threads(1)  # small networks: one thread is fastest
print("fast mode:", settings.FAST)

# %% [markdown]
# ## A scene with a history
# The reference scene (`mibe_lab.rollout.reference_scene`): `general_dense` test crowd 0 (seed
# 2,000,000: five circle-crossing humans) after 8 steps of the ORCA robot, so that there is a 9-state
# history for the GRU to remember. `reference_scene(steps=k)` is the same crowd after $k$ steps.

# %%
# NBVAL_CHECK_OUTPUT
config = scenario_config("general_dense")
history = [reference_scene(config, steps=k) for k in range(9)]
robot_history = np.stack([s.robot[0] for s in history])  # (9, 9)
human_history = np.stack([s.humans[0] for s in history])  # (9, 5, 5)
robot, humans = robot_history[-1], human_history[-1]
print("history:", robot_history.shape, human_history.shape, "| robot now at", np.round(robot[:2], 2))
distance = np.hypot(*(humans[:, :2] - robot[:2]).T) - humans[:, 4] - robot[4]
print("surface distance robot -> humans 1..5 (m):", np.round(distance, 2))

# %% [markdown]
# ## Tracing the shapes through Fig. 2a
# Networks read robot-centric features (`featurize`: origin at the robot, x-axis towards its goal)
# with a time axis: robot `(B, T, 6)` = $d_g, v_{pref}, \theta, r, v_x, v_y$ and humans
# `(B, T, N, 7)` = $p_x, p_y, v_x, v_y, r, d_a, r + r_0$. Below, the current scene alone
# (`B = 1`, `T = 1`, `N = 5`), through a freshly initialised network of the paper's sizes
# (`NetConfig()`: U = 12 sectors, width 64, 2 attention layers), calling each module by hand.

# %%
# NBVAL_CHECK_OUTPUT
torch.manual_seed(0)
fresh = MIBE(NetConfig()).eval()
f = featurize(robot[None], humans[None])
robot_in, humans_in = f.robot[:, None], f.humans[:, None]  # add the time axis T = 1
with torch.no_grad():
    extended = fresh.extended_humans(humans_in, None)  # eq. 5-6: [s_i, I_i]
    embedded = fresh.temporal.embed(robot_in, extended)  # F of eq. 7-8, robot = node 0
    memory = fresh.temporal.forward_window(robot_in, extended)  # G of eq. 7-8
    features, chi = fresh.spatial(memory)  # eq. 9-11, both layers
    q = fresh.head(features[..., 0, :])  # dueling head on the robot's node
    q_net, hidden = fresh.q_values(robot_in, humans_in)
stages = [("robot features", robot_in, "featurize"), ("human features", humans_in, "featurize"),
          ("APG-extended humans s~", extended, "eq. 5-6, 7 + U"),
          ("embeddings F(s)", embedded, "eq. 7-8, robot + N nodes"),
          ("GRU memories M", memory, "eq. 7-8"), ("GAT features h", features, "eq. 9-11"),
          ("attention chi", chi, "eq. 10, per layer"), ("Q", q, "81 actions")]
for name, tensor, where in stages:
    print(f"{name:24s} {str(tuple(tensor.shape)):20s} {where}")
print("hidden returned for the next step:", tuple(hidden.shape), "= (B, N + 1, H)")
print("stage by stage equals net.q_values:", torch.allclose(q, q_net, atol=1e-6))

# %% [markdown]
# The memory is what makes the network recurrent. `q_values` takes a window of `T` steps and the
# memory before it (`None` = zeros, an episode's start) and returns Q for every step plus the
# memory after the last; running the 9-state history in one call or step by step, carrying
# `hidden`, is the same computation. A batch of `B` scenes goes through in one call too.

# %%
# NBVAL_CHECK_OUTPUT
window = featurize(robot_history, human_history)  # (9, 6), (9, 5, 7): the 9 states as a batch ...
robot_window, humans_window = window.robot[None], window.humans[None]  # ... now (1, 9, 6), (1, 9, 5, 7)
with torch.no_grad():
    q_window, hidden_window = fresh.q_values(robot_window, humans_window)
    carried = None
    for t in range(robot_window.shape[1]):
        q_step, carried = fresh.q_values(robot_window[:, t:t + 1], humans_window[:, t:t + 1], None, carried)
    q_batch, _ = fresh.q_values(window.robot[:, None], window.humans[:, None])  # 9 scenes, no memory
print("window:", tuple(q_window.shape), "| memory after it:", tuple(hidden_window.shape))
print("step by step equals the window:", torch.allclose(q_step[:, 0], q_window[:, -1], atol=1e-5))
print("as a batch of 9 scenes:", tuple(q_batch.shape))
print("memory changes Q of the last state:",
      not torch.allclose(q_batch[-1, 0], q_window[0, -1], atol=1e-4))


# %% [markdown]
# ## Parameter counts
# Most of the network is the dueling head (two 128-128 streams on the robot's 64 features, the
# paper gives no sizes, so these are SG-D3QN's); the three interaction modules together hold half.

# %%
# NBVAL_CHECK_OUTPUT
def count(module):
    return sum(p.numel() for p in module.parameters())


ablation = MIBE(NetConfig(multi_interaction=False))
rows = {"MIBE (APG + GRU + GAT)": fresh, "ablation (plain GAT)": ablation}
for label, net_ in rows.items():
    parts = ", ".join(f"{name} {count(child):,}" for name, child in net_.named_children())
    print(f"{label:24s} {count(net_):7,} = {parts}")
temporal = fresh.temporal
print(f"  of which temporal: robot F {count(temporal.robot_embedding):,}, human F "
      f"{count(temporal.human_embedding):,} (19 inputs), GRU {count(temporal.gru):,}")

# %% [markdown]
# ## The ablation switch
# `NetConfig(multi_interaction=False)` is the paper's ablation baseline, "only fundamental spatial
# interactions between the robot and pedestrians": no APG and no GRU. Each agent's 6 or 7 features
# are embedded straight into node features of the same width, and graph attention + the same head
# follow. The network has no memory: `hidden` comes back `None`, and passing one is an error.

# %%
# NBVAL_CHECK_OUTPUT
with torch.no_grad():
    nodes = ablation.embedding(robot_in, humans_in)  # no APG: 7 features per human
    features_ablation, chi_ablation = ablation.spatial(nodes)
    q_ablation, hidden_ablation = ablation.q_values(robot_in, humans_in)
print("recurrent:", fresh.recurrent, "->", ablation.recurrent)
print(f"{'node features':24s} {tuple(nodes.shape)}")
print(f"{'GAT features h':24s} {tuple(features_ablation.shape)}")
print(f"{'Q':24s} {tuple(q_ablation.shape)}, hidden = {hidden_ablation}")
try:
    ablation.q_values(robot_in, humans_in, None, hidden)
except ValueError as error:
    print("with a memory:", error)

# %% [markdown]
# ## One forward pass, drawn
# Now the network that acts: the shipped checkpoint `data/checkpoints/general_dense/mibe.pt` if it
# is there (trained by `mibe-lab train --method mibe --scenario general_dense`), otherwise a
# randomly initialised MIBE, which still shows *what* is computed but not what training makes of
# it. The network runs over the 9-state history, so its memory is the episode's.

# %%
CHECKPOINT = checkpoint_path("general_dense", "mibe")
if CHECKPOINT.exists():
    policy = make_policy("mibe", config, checkpoint=CHECKPOINT)
    print(f"weights: the shipped checkpoint {CHECKPOINT.relative_to(settings.DATA_DIR.parent)}")
else:
    torch.manual_seed(0)
    policy = QPlanningPolicy(MIBE().eval(), ConstantVelocityPredictor(dt=config.time_step), config,
                             RewardConfig(), PlanConfig(), gamma=TrainConfig().gamma)
    print(f"weights: RANDOM (torch.manual_seed(0)): no checkpoint at {CHECKPOINT.relative_to(settings.DATA_DIR.parent)} yet; the numbers "
          "below show the computation, not trained behaviour")
net = policy.net
with torch.no_grad():
    q_all, _ = net.q_values(robot_window, humans_window)
    chi_all = net.attention(robot_window, humans_window)  # (1, 9, layers, N + 1, N + 1)
q_now, chi_now = q_all[0, -1].numpy(), chi_all[0, -1].numpy()
best = int(q_now.argmax())
print(f"greedy action: {best} = {action_label(best, robot[7])}, Q = {q_now[best]:.3f} "
      f"(Q ranges {q_now.min():.3f} .. {q_now.max():.3f})")
print("robot's attention per layer (self, humans 1..5):")
for layer, row in enumerate(chi_now[:, 0]):
    print(f"  layer {layer + 1}:", np.round(row, 3))

# %% [markdown]
# Is the most attended human the nearest? The cell below puts each human's weight beside what the
# robot could measure about it now: its surface distance, how fast it closes in on the robot (the
# relative velocity along the line between them, positive when approaching), and its bearing from
# the robot's way to the goal.

# %%
rel = humans[:, :2] - robot[:2]
dist = np.hypot(rel[:, 0], rel[:, 1])
closing = -((humans[:, 2:4] - robot[2:4]) * rel).sum(-1) / dist
goal_way = np.arctan2(robot[6] - robot[1], robot[5] - robot[0])
bearing = np.degrees((np.arctan2(rel[:, 1], rel[:, 0]) - goal_way + np.pi) % (2 * np.pi) - np.pi)
print("human  surface distance (m)  closing speed (m/s)  bearing from the goal way (deg)  layer 1  layer 2")
for i in range(len(humans)):
    print(f"{i + 1:5d}  {dist[i] - humans[i, 4] - robot[4]:20.2f}  {closing[i]:19.2f}  {bearing[i]:31.0f}"
          f"  {chi_now[0, 0, i + 1]:7.3f}  {chi_now[1, 0, i + 1]:7.3f}")
gap = dist - humans[:, 4] - robot[4]
meet = np.where(closing > 0, gap / np.maximum(closing, 1e-9), np.inf)  # s until the gap closes
top = int(chi_now[1, 0, 1:].argmax())
print(f"layer 1: largest weight / smallest {chi_now[0, 0].max() / chi_now[0, 0].min():.2f}; "
      f"layer 2: {chi_now[1, 0].max() / chi_now[1, 0].min():.2f}")
print(f"layer 2 peaks on human {top + 1}: "
      + "; ".join(f"{what}: {'yes' if top == int(k) else f'no (human {int(k) + 1})'}" for what, k in (
          ("the nearest", gap.argmin()), ("the most directly ahead", np.abs(bearing).argmin()),
          ("the fastest closing", closing.argmax()), ("the soonest to meet", meet.argmin()))))

# %% [markdown]
# The second layer need not peak on the nearest human, and the cell above says whom it picks in
# this scene and how selective each layer is. Two things make a far choice unsurprising. The
# weights are computed from each node's *features after the GRU memory and the first layer*, not
# from the current distance, so where a human is heading, how fast, and who is around it count: a
# human straight ahead on the robot's way, closing fast, is the one the robot meets first even from
# farther away. And the Q head reads the weighted *sum* of the nodes, so a weight is also a
# proportion in a mixture, not only a measure of concern. Read attention as what the network mixes,
# not as an explanation of its choice (an attention layer's weights are known to be a poor guide to
# what a model relies on); lesson 12's ablation, which removes the whole module, is the test of
# whether it helps.
#
# Left and middle: the robot's row $\chi_{0,n}$ of each attention layer (eq. 10) as edges over the
# scene, wider and darker for more weight. Right: the 81 Q values in the robot's frame, the goal
# straight up: each ring is one of the 5 speeds (0.13 to 1 m/s), each wedge one of the 16 headings,
# the stop action in the centre; the star is the greedy action.

# %%
fig = plt.figure(figsize=(15, 4.8), layout="constrained")
for layer in range(chi_now.shape[0]):
    ax = fig.add_subplot(1, 3, layer + 1)
    plot_attention(ax, robot, humans, chi_now[layer, 0])
    ax.set_title(rf"layer {layer + 1}: robot's attention $\chi_{{0,n}}$")
plot_q_polar(q_now, ax=fig.add_subplot(1, 3, 3, projection="polar"), v_pref=robot[7],
             title="Q of the 81 actions (robot frame; ☆ = greedy)")
plt.show()

# %% [markdown]
# How much does the memory matter for this network? The same scene seen without history (an
# episode start, `hidden = None`) against the scene at the end of its 9-step history:

# %%
with torch.no_grad():
    q_fresh_start = net.q_values(robot_window[:, -1:], humans_window[:, -1:])[0][0, -1].numpy()
print(f"greedy with history:    {action_label(int(q_now.argmax()), robot[7])}")
print(f"greedy without history: {action_label(int(q_fresh_start.argmax()), robot[7])}")
print(f"largest change of a Q value: {np.abs(q_now - q_fresh_start).max():.3f}")

# %% [markdown]
# ## Summary
# * Fig. 2a is three modules and a head: features `(B, T, N, 7)` → APG-extended `(B, T, N, 19)` →
#   embeddings and GRU memories `(B, T, N + 1, 64)` → attention features `(B, T, N + 1, 64)` and
#   weights `(B, T, 2, N + 1, N + 1)` → Q `(B, T, 81)` from the robot's node.
# * The GRU makes the network recurrent: `q_values` returns the memory `(B, N + 1, 64)` to pass back
#   in at the next step; a window in one call equals the same steps one by one.
# * 120,338 parameters, half of them in the dueling head. `multi_interaction=False` drops the APG
#   and the GRU (94,610 parameters, no memory), the ablation of Tables 3-4.
# * Q is indexed in the robot's frame, so the polar map reads the same in any scene orientation.

# %% [markdown]
# ## Exercises
# 1. **The dueling head.** Write `dueling_q(value, advantage)`: `value` `(B,)` and `advantage`
#    `(B, A)` in, $Q = V + A - \overline{A}$ `(B, A)` out. `check_dueling_q` compares it with a
#    `DuelingHead`.
# 2. The last 12 columns of the APG-extended states are the grid of eq. 5-6: check that they equal
#    `angular_grid` of the robot-centric human positions.
# 3. The dueling head subtracts the mean advantage, so the mean of Q over the 81 actions is the
#    value stream $V$: check it with `fresh.head.value`.
# 4. The ablation has no memory: its Q of the last state of a window does not depend on the
#    earlier states.

# %%
from mibe_lab.exercises import check_dueling_q, solutions


def dueling_q(value, advantage):
    raise NotImplementedError  # your code here


passed = check_dueling_q(dueling_q)

# %% [markdown]
# ### Solution
# A worked answer is `mibe_lab.exercises.solutions.dueling_q`; the hidden cell below checks it with the same checker (expand it once you have tried).

# %% jupyter={"source_hidden": true}
# NBVAL_CHECK_OUTPUT
assert check_dueling_q(solutions.dueling_q)
# 2.-4.
with torch.no_grad():
    grid = angular_grid(f.humans[..., :2].numpy(), sectors=12, radius=3.0)  # (1, N, 12)
    assert np.allclose(extended[0, 0, :, 7:].numpy(), grid[0], atol=1e-5)
    robot_node = features[..., 0, :]
    assert torch.allclose(q.mean(-1), fresh.head.value(robot_node).squeeze(-1), atol=1e-5)
    q_ablation_window, _ = ablation.q_values(robot_window, humans_window)
    q_ablation_last, _ = ablation.q_values(robot_window[:, -1:], humans_window[:, -1:])
    assert torch.allclose(q_ablation_window[:, -1], q_ablation_last[:, -1], atol=1e-6)
print("all checks passed")
