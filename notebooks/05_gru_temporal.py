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
# # 05 · Temporal interaction: why memory matters (eq. 7-8)
#
# **What you will learn:** what a GRU memory (eq. 7-8) adds to a crowd's states, measured in a small forecasting experiment. **Needs:** lesson 04. **Time:** about 30 minutes.
#
# A single snapshot of a crowd says where everyone *is*, not where they are *going*. MIBE-DRL
# therefore runs every agent's state through a fully connected embedding $F$ and a GRU $G$ whose
# hidden state $M$ is carried from one control step to the next (eq. 7-8):
#
# $$M_0^t = G\big(M_0^{t-1}, F(s_0^t)\big),\qquad M_i^t = G\big(M_i^{t-1}, F(\tilde s_i^t)\big)$$
#
# for the robot (node 0) and every human $i$ (with the APG-extended state $\tilde s_i$ of notebook
# 04). $M^t$ is the GRU's memory; it feeds the graph attention of notebook 06. The GRU's gates decide
# what to keep from the past and what to overwrite.
#
# This notebook runs a small **real experiment** to show what memory buys: from *positions only*,
# forecast where each pedestrian will be one step (0.25 s) later. A model that sees one frame cannot
# know anyone's velocity; a GRU over a few frames can.

# %%
# %matplotlib inline
import time

import matplotlib.pyplot as plt
import numpy as np
import torch

from mibe_lab import settings
from mibe_lab.config import NetConfig, scenario_config
from mibe_lab.inductive_bias.temporal import TemporalModule
from mibe_lab.sim.crowd import CrowdSim
from mibe_lab.viz.notebook import compact_figures

compact_figures()  # small inline PNGs: an 80-dpi, 256-colour palette

print("fast mode:", settings.FAST)

# %% [markdown]
# ## The module
# `TemporalModule` has two embeddings $F$ (robot and humans have different widths) and one GRU $G$
# shared by all nodes. `step` is the online form of eq. 7-8 (one control step, memory passed back
# in); `forward_window` runs a history window at once for training. They are the same computation:

# %%
# NBVAL_CHECK_OUTPUT
torch.manual_seed(0)
module = TemporalModule()  # paper sizes: robot 6 features, humans 7 + U = 19, hidden 64
robot_feats, human_feats = torch.randn(2, 5, 6), torch.randn(2, 5, 3, 19)  # (B, T, ...), 3 humans
window = module.forward_window(robot_feats, human_feats)  # (B, T, N + 1, H)
memory = None
for t in range(5):
    out, memory = module.step(robot_feats[:, t], human_feats[:, t], memory)
print("window output", tuple(window.shape), "| step-by-step equals window:",
      torch.allclose(out, window[:, -1], atol=1e-6))

# %% [markdown]
# ## Data: ORCA crowds
# Humans in the `general_dense` scene walk with ORCA among themselves and pick new goals when they
# arrive. The robot is invisible to them, so we park it 20 m away: the crowd moves exactly as in any
# episode, for the whole 25 s (100 steps). We record every human's position at every step.

# %%
# NBVAL_CHECK_OUTPUT
config = scenario_config("general_dense", robot_start=(0.0, -20.0), robot_goal=(0.0, -19.0))
episodes = settings.fast_or(200, 60)
sim = CrowdSim(config, episodes)
sim.reset(np.arange(episodes))
states = [sim.humans[..., :4].copy()]
while not sim.done.all():
    sim.step(np.zeros((episodes, 2)))  # the parked robot stands still
    states.append(sim.humans[..., :4].copy())
states = np.stack(states, 1)  # (episodes, T + 1, N, 4): position and velocity
positions = states[..., :2]
print("positions", positions.shape[1:], "per episode;", "every episode ran to the time limit:",
      bool((sim.steps == config.max_steps).all()))

# %% [markdown]
# From each episode we cut windows of $K = 4$ consecutive frames (0.75 s of history) and ask for
# the displacement to the next frame. Train on 80% of the episodes, test on the other 20%.

# %%
K = 4
inputs, targets, owner = [], [], []
for t in range(K - 1, positions.shape[1] - 1):
    inputs.append(states[:, t - K + 1:t + 1])  # (E, K, N, 4)
    targets.append(positions[:, t + 1] - positions[:, t])  # (E, N, 2)
    owner.append(np.arange(episodes))
with_velocity = torch.tensor(np.concatenate(inputs), dtype=torch.float32)
inputs = with_velocity[..., :2]  # positions only, for now
targets = torch.tensor(np.concatenate(targets), dtype=torch.float32)
owner = np.concatenate(owner)
train, test = owner < int(0.8 * episodes), owner >= int(0.8 * episodes)
print(f"{int(train.sum())} training and {int(test.sum())} test windows of shape {tuple(inputs.shape[1:])}")


# %% [markdown]
# ## Two models, one architecture
# Both are a `TemporalModule` (embedding $F$ + GRU $G$, width 32) on 2-D positions, followed by a
# linear read-out of $M_i^t$; the only difference is how many frames the GRU sees:
# * **one frame**: $M_i^t = G(0, F(p_i^t))$, the memory starts empty at every prediction;
# * **GRU over 4 frames**: $M_i^t = G(M_i^{t-1}, F(p_i^t))$ rolled over $p_i^{t-3}, \dots, p_i^t$.
#
# The robot node is fed zeros and ignored. Same seed, same optimiser, same number of updates.

# %%
def train_forecaster(frames, updates, seed=0, inputs=inputs):
    """Train TemporalModule + linear read-out on the last `frames` frames; return (model, test MSE)."""
    torch.manual_seed(seed)
    net = TemporalModule(NetConfig(embed_dim=32, hidden_dim=32), robot_dim=2, human_dim=inputs.shape[-1])
    head = torch.nn.Linear(32, 2)
    optimiser = torch.optim.Adam([*net.parameters(), *head.parameters()], lr=3e-3)

    def predict(x):
        memory = net(torch.zeros(len(x), frames, 2), x[:, -frames:])  # (B, frames, N + 1, H)
        return head(memory[:, -1, 1:])  # the humans' last memories -> displacement (B, N, 2)

    x_train, y_train = inputs[train], targets[train]
    batches = torch.Generator().manual_seed(seed)
    for _ in range(updates):
        pick = torch.randint(len(x_train), (256,), generator=batches)
        loss = ((predict(x_train[pick]) - y_train[pick]) ** 2).sum(-1).mean()
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
    with torch.no_grad():
        mse = ((predict(inputs[test]) - targets[test]) ** 2).sum(-1).mean().item()
    return predict, mse


torch.set_num_threads(1)  # models this small train faster without thread hand-offs
updates = settings.fast_or(1000, 250)
start = time.perf_counter()
one_frame, mse_one = train_forecaster(1, updates)
gru, mse_gru = train_forecaster(K, updates)
print(f"{updates} updates each, {time.perf_counter() - start:.1f} s")

# %% [markdown]
# Two references without learning: **stand still** (predict no motion, the best guess without any
# idea of velocity) and **constant velocity** (repeat the last displacement, which needs two frames).

# %%
still = (targets[test] ** 2).sum(-1).mean().item()
last_step = inputs[test][:, -1] - inputs[test][:, -2]
constant = ((last_step - targets[test]) ** 2).sum(-1).mean().item()
results = {"stand still": still, "one frame": mse_one, "GRU, 4 frames": mse_gru, "constant velocity": constant}
for name, value in results.items():
    print(f"{name:18s} test MSE {value:.4f} m^2  (RMSE {100 * value ** 0.5:4.1f} cm)")
print(f"GRU / one frame: {mse_gru / mse_one:.3f}")

# %%
fig, (bars, path) = plt.subplots(1, 2, figsize=(10, 3.8), layout="constrained")
bars.bar(list(results), list(results.values()), color=["0.7", "tab:orange", "tab:blue", "0.4"])
bars.set(ylabel="test MSE of the next position (m²)", title="one-step forecast, 0.25 s ahead")
bars.tick_params(axis="x", labelsize=8)
# one test human through a whole episode: how far off is each one-step forecast?
episode, human = int(owner[test][0]), 0
windows = np.flatnonzero(owner == episode)  # in time order
steps = np.arange(K - 1, K - 1 + len(windows)) * config.time_step
with torch.no_grad():
    for name, model, color in (("one frame", one_frame, "tab:orange"), ("GRU, 4 frames", gru, "tab:blue")):
        error = (model(inputs[windows]) - targets[windows])[:, human].norm(dim=-1)
        path.plot(steps, 100 * error, color=color, label=name)
path.set(xlabel="time (s)", ylabel="forecast error (cm)", title=f"human {human + 1}, test episode {episode}")
path.legend(fontsize=8)
plt.show()

# %% [markdown]
# The one-frame model is barely better than standing still: a position alone carries almost no
# information about where a person is heading, because goals are random and re-sampled on arrival.
# The GRU, reading the same frames in sequence, recovers the velocity and comes close to the
# constant-velocity extrapolation; its error spikes only where a human reached a goal and turned
# towards a new one, which no history can foresee.

# %% [markdown]
# ## With the velocities MIBE-DRL sees
# Positions alone are not what MIBE-DRL gets: every human's state already holds its velocity (the
# motion over the last step). The same experiment on position and velocity asks what memory adds
# *then*, against constant velocity read from the current state alone.

# %%
one_frame_v, mse_one_v = train_forecaster(1, updates, inputs=with_velocity)
gru_v, mse_gru_v = train_forecaster(K, updates, inputs=with_velocity)
observed = with_velocity[test][:, -1, :, 2:4] * config.time_step  # the state's velocity x dt
constant_v = ((observed - targets[test]) ** 2).sum(-1).mean().item()
with_v = {"one frame": mse_one_v, "GRU, 4 frames": mse_gru_v, "constant velocity": constant_v}
for name, value in with_v.items():
    print(f"{name:18s} test MSE {value:.5f} m^2  (RMSE {100 * value ** 0.5:4.1f} cm)")
print(f"GRU / one frame: {mse_gru_v / mse_one_v:.3f} (positions only: {mse_gru / mse_one:.3f})")

# %% [markdown]
# Read the two ratios together. From positions, memory is what makes a forecast possible at all.
# Once the state holds the velocity, a single frame already knows where a pedestrian is heading,
# and what a few frames add is what the last velocity cannot say: a turn or a slowing that has
# begun. The cell above prints how much that is in this crowd, whose ORCA humans walk straight
# between goals. Lesson 12's ablation weighs the memory together with the rest of the
# multi-interaction network.
#
# ## Summary
# * Eq. 7-8: each agent's state is embedded by $F$ and folded into a GRU memory
#   $M^t = G(M^{t-1}, F(s^t))$; robot and humans share $G$, so all memories live in one space.
# * `TemporalModule.step` (online) and `forward_window` (training) compute the same thing.
# * From positions alone, memory is what makes a forecast possible: the GRU beats a one-frame model
#   by the ratio printed above. With the velocities MIBE-DRL's states hold, a single frame already
#   forecasts well, and memory adds only what the last velocity cannot say (turns, slowing).

# %% [markdown]
# ## Exercises
# 1. **One GRU step.** Write `gru_cell(x, h, w_ih, w_hh, b_ih, b_hh)`, the $G$ of eq. 7-8 for one
#    input, in PyTorch's layout (rows: reset gate $r$, update gate $z$, candidate $n$):
#    $r = \sigma(W_{ir}x + b_{ir} + W_{hr}h + b_{hr})$, $z = \sigma(W_{iz}x + b_{iz} + W_{hz}h + b_{hz})$,
#    $n = \tanh(W_{in}x + b_{in} + r \odot (W_{hn}h + b_{hn}))$, $h' = (1 - z)\odot n + z \odot h$.
#    `check_gru_cell` compares it with `torch.nn.GRUCell`.
# 2. The GRU was given 4 frames. Is 2 enough to know a velocity? Train a 2-frame model with the same
#    budget and compare it with the one-frame model.
# 3. The hidden state is the memory: check that `step` started from the memory after the first 4
#    steps reproduces the 5th step of `forward_window`.

# %%
from mibe_lab.exercises import check_gru_cell, solutions


def gru_cell(x, h, w_ih, w_hh, b_ih, b_hh):
    raise NotImplementedError  # your code here


passed = check_gru_cell(gru_cell)

# %% [markdown]
# ### Solution
# A worked answer is `mibe_lab.exercises.solutions.gru_cell`; the hidden cell below checks it with the same checker (expand it once you have tried).

# %% jupyter={"source_hidden": true}
assert check_gru_cell(solutions.gru_cell)
# 2. and 3.
_, mse_two = train_forecaster(2, updates)
print(f"2 frames: test MSE {mse_two:.4f} m^2")
assert mse_two < 0.5 * mse_one, "two frames already reveal the velocity"
assert mse_gru < 0.2 * mse_one, "the GRU should forecast far better than a single frame"
memory4 = module.forward_window(robot_feats[:, :4], human_feats[:, :4])[:, -1]
fifth, _ = module.step(robot_feats[:, 4], human_feats[:, 4], memory4)
assert torch.allclose(fifth, window[:, 4], atol=1e-6)
print("all checks passed")
