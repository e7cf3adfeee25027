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
# # 06 · Spatial interaction: graph attention (eq. 9-11)
#
# **What you will learn:** graph attention (eq. 9-11): how much each agent weighs every other. **Needs:** lesson 05. **Time:** about 30 minutes.
#
# After the APG (notebook 04) and the GRU (notebook 05) every agent has a memory $M^t$. The spatial
# interaction module lets the agents look at each other: the robot and the humans are the nodes of
# a graph, and each node $m$ takes a weighted mix of the others, the weights $\chi_{m,n}$ learned
# from the nodes' features. Query and key projections $q_m = f_Q(M_m^t)$, $k_n = f_K(M_n^t)$ give
# the score, a softmax over the neighbourhood $N_m$ the weight, and the weighted sum the response:
#
# $$e_{m,n} = \mathrm{LeakyReLU}\big(f_{att}(q_m \,\|\, k_n)\big),\qquad
#   \chi_{m,n} = \frac{\exp(e_{m,n})}{\sum_{k\in N_m}\exp(e_{m,k})},\qquad
#   h_m^t = \sigma\Big(\sum_{n\in N_m}\chi_{m,n}\,W M_n^t\Big) \qquad\text{(eq. 9-11)}$$
#
# The robot's row $\chi_{0,n}$ says how much the robot "looks at" each pedestrian. This notebook
# draws it for an untrained module, trains the module briefly on a toy task and watches the
# attention concentrate.

# %%
# %matplotlib inline
import matplotlib.pyplot as plt
import numpy as np
import torch
from IPython.display import display

from mibe_lab import settings
from mibe_lab.config import NetConfig, scenario_config
from mibe_lab.evaluate import run_episodes
from mibe_lab.inductive_bias.angular_grid import append_angular_grid
from mibe_lab.inductive_bias.graph_attention import GraphAttention
from mibe_lab.inductive_bias.temporal import TemporalModule
from mibe_lab.nets.base import featurize
from mibe_lab.policies import make_policy
from mibe_lab.rollout import reference_scene
from mibe_lab.viz.attention_plot import attention_explorer, attention_view
from mibe_lab.viz.notebook import compact_figures

compact_figures()  # small inline PNGs: an 80-dpi, 256-colour palette

# %% [markdown]
# **How the equations are read** (`graph_attention` module docstring, each choice tested):
# * Eq. 9 prints $q_m \| k_m$, a typo: $e_{m,n}$ must depend on $n$, so the pair is $q_m \| k_n$.
#   $f_{att}$ is a bias-free linear map (GAT's attention vector $a$), computed as
#   $a_q\cdot q_m + a_k\cdot k_n$, the same number without building all concatenations.
# * **Neighbourhood**: every present agent, the node itself included (GAT's self-loop).
# * **Value projection** $W$: eq. 11 as printed sums $M_n$ directly; the cited GAT (and RGL,
#   SG-D3QN) weigh $W M_n$. $\sigma$ is ReLU.
# * **Stacking**: layers add their response to their input (residual), so the robot keeps its own
#   memory however little it attends to itself. The paper's network stacks 2 layers of width 64;
#   the demonstration below uses 1 layer of width 32 to train in seconds.
# * **Masking**: absent humans get weight exactly 0.
#
# ## The pipeline of Fig. 2a
# World state → robot-centric features (`featurize`) → APG-extended human states → `TemporalModule`
# (eq. 7-8) → `GraphAttention` (eq. 9-11). We start every scene with an empty memory (a window of
# one step), which keeps the robot movable in the explorer below.

# %%
net_config = NetConfig(embed_dim=32, hidden_dim=32, gat_layers=1)
torch.manual_seed(0)
temporal, attention = TemporalModule(net_config), GraphAttention(net_config)
readout = torch.nn.Linear(net_config.hidden_dim, 1)


def attend(robot, humans):
    """World states (B, 9), (B, N, 5) -> node features (B, N + 1, H), weights (B, layers, N + 1, N + 1)."""
    features = featurize(robot, humans)
    extended = append_angular_grid(features.humans)  # (B, N, 7 + U)
    memory = temporal(features.robot[:, None], extended[:, None])[:, 0]  # (B, N + 1, H)
    return attention(memory)


def robot_attention(robot, humans):
    """The (N + 1, N + 1) weights of the only layer for one scene, as a NumPy array."""
    with torch.no_grad():
        return attend(robot, humans)[1][0, 0].numpy()


# %% [markdown]
# The reference scene (`mibe_lab.rollout.reference_scene()`: `general_dense` test crowd 0 after 8
# steps of the ORCA robot), and the attention of the untrained
# module: close to uniform ($1/6$ for the robot and 5 humans), unrelated to the geometry.

# %%
# NBVAL_CHECK_OUTPUT
config = scenario_config("general_dense")
sim = reference_scene(config)
robot, humans = sim.robot.copy(), sim.humans.copy()
distance = np.hypot(*(humans[0, :, :2] - robot[0, :2]).T) - humans[0, :, 4] - robot[0, 4]
print("surface distance robot -> humans 1..5 (m):", np.round(distance, 2))
print("robot's attention (self, humans 1..5):   ", np.round(robot_attention(robot, humans)[0], 3))

# %%
fig, _ = attention_view(robot_attention, robot[0], humans[0])
display(fig)

# %% [markdown]
# ## A toy task that needs attention
# Train the module and a linear read-out of the robot node's output to predict the robot's
# **distance to the closest pedestrian**. The answer sits in one node (the closest human), so a
# good solution is to attend to it. Scenes: every state of ORCA episodes from the *train* seeds;
# the last 20% of scenes are held out.

# %%
records = run_episodes(make_policy("orca", config), config, settings.fast_or(60, 30), phase="train",
                       record=True)
scenes_robot, scenes_humans = np.concatenate(records.robot_path), np.concatenate(records.human_path)
features = featurize(scenes_robot, scenes_humans)
closest = (features.humans[..., 5] - features.humans[..., 6]).min(-1).values  # surface distance (m)
nearest = features.humans[..., 5].argmin(-1)  # index of the closest human
split = int(0.8 * len(closest))
print(f"{len(closest)} scenes: {split} to train on, {len(closest) - split} held out")


def weight_on_nearest(index):
    """Mean weight the robot puts on its closest human, over scenes `index`."""
    with torch.no_grad():
        weights = attend(scenes_robot[index], scenes_humans[index])[1][:, 0, 0, 1:]  # (S, N)
    return weights.gather(1, nearest[index, None]).mean().item()


held_out = np.arange(split, len(closest))
before = weight_on_nearest(held_out)
parameters = [*temporal.parameters(), *attention.parameters(), *readout.parameters()]
optimiser = torch.optim.Adam(parameters, lr=3e-3)
batches = torch.Generator().manual_seed(0)
history = []
for update in range(settings.fast_or(600, 300)):
    pick = torch.randint(split, (128,), generator=batches).numpy()
    nodes, _ = attend(scenes_robot[pick], scenes_humans[pick])
    loss = ((readout(nodes[:, 0, :]).squeeze(-1) - closest[pick]) ** 2).mean()
    optimiser.zero_grad()
    loss.backward()
    optimiser.step()
    if update % 25 == 0:
        history.append((update, loss.item(), weight_on_nearest(held_out)))
after = weight_on_nearest(held_out)
with torch.no_grad():
    error = (readout(attend(scenes_robot[held_out], scenes_humans[held_out])[0][:, 0]).squeeze(-1)
             - closest[held_out]).abs().mean().item()
print(f"robot's weight on its closest human (held-out scenes): {before:.2f} before, {after:.2f} after")
print(f"held-out mean absolute error of the predicted distance: {100 * error:.1f} cm")

# %%
steps, losses, focus = np.array(history).T
fig, (ax_loss, ax_focus) = plt.subplots(1, 2, figsize=(10, 3.2), layout="constrained")
ax_loss.semilogy(steps, losses)
ax_loss.set(xlabel="update", ylabel="training MSE (m²)", title="toy task: closest-human distance")
ax_focus.plot(steps, focus, color="tab:red")
ax_focus.axhline(1 / 6, color="0.5", ls="--", lw=0.8, label="uniform (1/6)")
ax_focus.set(xlabel="update", ylabel=r"$\chi_{0,\mathrm{closest}}$", ylim=(0, 1),
             title="robot's attention on its closest human (held out)")
ax_focus.legend(fontsize=8)
plt.show()

# %% [markdown]
# The same scene after training: the robot now looks mostly at the person nearest to it.

# %%
fig, _ = attention_view(robot_attention, robot[0], humans[0])
display(fig)

# %% [markdown]
# On the right, *every* row now points at the robot's closest human, not only the robot's. The
# scores of eq. 9 are a row term plus a column term ($a_q\cdot q_m + a_k\cdot k_n$), and wherever
# the LeakyReLU is linear the softmax of each row cancels the row term. So the training, which only
# shaped the robot's row, raised the key $k_n$ of "the human closest to the robot" for all rows
# alike: in robot-centric features, "close to the robot" is a property of the human's own node.
# This is not a quirk of the toy task but the known **static attention** limit of GAT (Brody, Alon
# and Yahav, *How attentive are graph attention networks?*, ICLR 2022): with
# $e_{m,n} = \mathrm{LeakyReLU}(a_q\cdot q_m + a_k\cdot k_n)$ and a LeakyReLU that only rescales, every
# row ranks the keys by the same $a_k\cdot k_n$, so all nodes attend to the same "best" node and a
# node cannot prefer a different neighbour than the others do. **GATv2** moves the nonlinearity
# between the projection and the attention vector,
# $e_{m,n} = a^\top \mathrm{LeakyReLU}\big(W [M_m \,\|\, M_n]\big)$, which makes the ranking depend
# on the query (*dynamic* attention) at the same cost. MIBE-DRL, RGL and SG-D3QN use the GAT form;
# stacking layers (the paper's 2) and residual connections give rows some freedom back.
#
# ## Explore
# Move the robot through the crowd and watch the trained attention follow the closest pedestrian.
# (The sliders need a live kernel: until the cell has run, a line of text such as `VBox(children=(HBox(...` stands where the sliders will be.)

# %%
attention_explorer(robot_attention, robot[0], humans[0])

# %% [markdown]
# In MIBE-DRL the same module is trained end to end by the Q-learning loss, so what the robot
# attends to is whatever helps predict the value of its actions; the toy task only shows that the
# weights can learn to pick out the relevant agent.
#
# ## Summary
# * Eq. 9-11: scores from queries and keys of every pair of nodes, a softmax over each node's
#   neighbourhood, and a weighted sum of projected memories.
# * Untrained, the weights are near uniform; trained on a task whose answer lives in one node, the
#   robot's row concentrates on that node.
# * Rows sum to 1 over present nodes; absent humans receive exactly 0.
# * GAT's attention is *static*: every row ranks the nodes alike (GATv2 makes it dynamic).

# %% [markdown]
# ## Exercises
# 1. **Eq. 9-10 written out.** Write `attention_weights(layer, nodes, mask)` for one scene: the
#    literal concatenation $e_{m,n} = \mathrm{LeakyReLU}(a^\top [q_m \| k_n], 0.2)$ with the layer's
#    `f_q`, `f_k`, `f_att`, then a softmax over the present nodes of each row (`mask` `(K,)`; absent
#    nodes get weight 0, and their own rows are 0). `check_attention_weights` compares it with the
#    layer's own weights.
# 2. Mark human 1 absent with a mask in the pipeline above: its column must be 0 and every present
#    row must still sum to 1.

# %%
from mibe_lab.exercises import check_attention_weights, solutions


def attention_weights(layer, nodes, mask):
    raise NotImplementedError  # your code here


passed = check_attention_weights(attention_weights)

# %% [markdown]
# ### Solution
# A worked answer is `mibe_lab.exercises.solutions.attention_weights`; the hidden cell below checks it with the same checker (expand it once you have tried).

# %% jupyter={"source_hidden": true}
# NBVAL_CHECK_OUTPUT
assert check_attention_weights(solutions.attention_weights)
# the same on this scene's memories, and 2.
layer = attention.layers[0]
with torch.no_grad():
    features = featurize(robot, humans)
    memory = temporal(features.robot[:, None], append_angular_grid(features.humans)[:, None])[:, 0]
    q, k = layer.f_q(memory[0]), layer.f_k(memory[0])  # (N + 1, H)
    pairs = torch.cat([q[:, None].expand(-1, len(k), -1), k[None].expand(len(q), -1, -1)], -1)
    literal = torch.nn.functional.leaky_relu(layer.f_att(pairs).squeeze(-1), 0.2)
    assert torch.allclose(literal, layer.scores(memory)[0], atol=1e-5)
    mask = torch.ones(1, humans.shape[1] + 1, dtype=torch.bool)
    mask[0, 1] = False  # node 1 = human 1
    _, masked = attention(memory, mask)
    assert (masked[0, 0, :, 1] == 0).all()
    assert torch.allclose(masked[0, 0][mask[0]].sum(-1), torch.ones(humans.shape[1]))
print("all checks passed")
