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
# # 08 · Action strategy: a tree search over Q (eq. 25)
#
# **What you will learn:** the tree search of eq. 25: how width and depth trade latency for foresight, and whether foresight pays. **Needs:** lessons 03 and 07. **Time:** about 35 minutes.
#
# A Q network scores each action by what it expects from the state it sees now. MIBE-DRL adds
# foresight (the paper's "Action" prior, Fig. 6): treat the network's Q as the first planning
# step, expand the **top $w$** actions, move the robot by each, predict the crowd with a learned
# environment model (RGL's crowd forecasting; `StatePredictor` here), score the step with the
# environment's reward, and repeat from the new states down to depth $d$. The values are blended
# back up the tree by eq. 25,
#
# $$Q^{d}(s^t, a^t) = \frac{1}{d}\,Q(s^t, a^t) + \frac{d-1}{d}\Big(r^t_{new} + \bar\gamma\,
#   \max_{a'} Q^{d-1}\big(s^t_{new}, a'\big)\Big),\qquad Q^1 = Q,\qquad
#   \bar\gamma = \gamma^{\Delta t\cdot v_{pref}},$$
#
# and the robot takes the root action with the largest $Q^d$. The paper uses $w = 2$, $d = 5$ and
# notes that "when $d = 1$, the Q-value estimation degenerates to the original Q-value estimation".
#
# **How eq. 25 is read** (`mibe_lab.inductive_bias.tree_search` docstring, each point tested):
# * $d$ is the depth *remaining* at a node: the root of a $d = 5$ search blends $\frac15$ and
#   $\frac45$, its children $\frac14$ and $\frac34$, and so on (as in RGL). Unrolled along a branch,
#   $Q^d$ is the plain average of the $d$ estimates that trust the network after $k = 0 \dots d-1$
#   simulated steps, $r_0 + \bar\gamma r_1 + \dots + \bar\gamma^{k-1} r_{k-1} + \bar\gamma^k Q(s_k, a_k)$:
#   a deep plan counts as much as the network's own guess.
# * $\max_{a'}$ runs over the $w$ expanded children only; at the leaves $Q^1 = Q$, so there it is
#   the max over all 81.
# * A step that ends the episode (collision or success) contributes its reward alone.
# * Humans cannot see the robot, so their predicted future is the same on every branch: one
#   predictor call per level. The robot moves exactly as the simulator would move it.
# * A tree of width $w$ and depth $d$ has $\sum_{l<d} w^l$ nodes (31 for the paper's $w=2, d=5$),
#   evaluated level by level in $d$ batched network calls.

# %%
# %matplotlib inline
import time

import matplotlib.pyplot as plt
import numpy as np
import torch

from mibe_lab import settings
from mibe_lab.config import PlanConfig, RewardConfig, TrainConfig, scenario_config
from mibe_lab.evaluate import compute_metrics, format_table, run_episodes
from mibe_lab.inductive_bias.tree_search import plan
from mibe_lab.naming import checkpoint_path
from mibe_lab.nets import MIBE, ConstantVelocityPredictor
from mibe_lab.nets.base import featurize
from mibe_lab.policies import make_policy
from mibe_lab.policies.learned import QPlanningPolicy
from mibe_lab.rollout import reference_scene
from mibe_lab.viz.notebook import compact_figures
from mibe_lab.viz.planning_plot import plan_decision, planning_explorer, planning_view
from mibe_lab.viz.tree_plot import action_label, chosen_path, plot_tree, plot_tree_in_space, tree_size

compact_figures()  # small inline PNGs: an 80-dpi, 256-colour palette

torch.set_num_threads(1)  # small networks: one thread is fastest
print("fast mode:", settings.FAST)

# %% [markdown]
# ## The policy
# The shipped checkpoint `data/checkpoints/general_dense/mibe.pt` (network + trained state
# predictor) when it is there; otherwise a randomly initialised MIBE with a constant-velocity crowd
# model, which shows how the search works but not what a trained network decides.

# %%
config = scenario_config("general_dense")
CHECKPOINT = checkpoint_path("general_dense", "mibe")


def mibe_policy(width=2, depth=5):
    """The MIBE policy with tree search of width w and depth d (shipped weights, else random)."""
    if CHECKPOINT.exists():
        return make_policy("mibe", config, checkpoint=CHECKPOINT, planning_width=width, planning_depth=depth)
    torch.manual_seed(0)
    return QPlanningPolicy(MIBE().eval(), ConstantVelocityPredictor(dt=config.time_step), config,
                           RewardConfig(), PlanConfig(width=width, depth=depth), gamma=TrainConfig().gamma)


policy = mibe_policy()
where = CHECKPOINT.relative_to(settings.DATA_DIR.parent)
if CHECKPOINT.exists():
    print(f"weights: the shipped checkpoint {where}; predictor {type(policy.predictor).__name__}")
else:
    print(f"weights: RANDOM (torch.manual_seed(0)) with a constant-velocity crowd model: no "
          f"checkpoint at {where} yet")
print(f"planning: w = {policy.plan_config.width}, d = {policy.plan_config.depth}, "
      f"gamma_bar = {policy.gamma_bar:.4f}")

# %% [markdown]
# ## One decision
# The scene of notebook 07, `mibe_lab.rollout.reference_scene()`: test crowd 0 (seed 2,000,000)
# after 8 ORCA steps. The network first runs over
# the 8 earlier states, so the search starts from a memory of the episode so far (the shipped
# policies rebuild theirs from the last 3 states at every step, `memory="window"`, the window they
# were trained on).

# %%
# NBVAL_CHECK_OUTPUT
history = [reference_scene(config, steps=k) for k in range(9)]  # the scene after k = 0..8 steps
robot_history = np.stack([s.robot[0] for s in history])  # (9, 9)
human_history = np.stack([s.humans[0] for s in history])  # (9, 5, 5)
robot, humans = robot_history[-1], human_history[-1]
print("robot at", np.round(robot[:2], 2), "| humans at\n", np.round(humans[:, :2], 2))

# %%
earlier = featurize(robot_history[:-1], human_history[:-1])
with torch.no_grad():
    _, memory = policy.net.q_values(earlier.robot[None], earlier.humans[None])  # (1, N + 1, 64)
result = plan_decision(policy, robot, humans, width=2, depth=5, hidden=memory)
action, greedy = int(result.action[0]), int(result.root_q[0].argmax())
print(f"planned (w = 2, d = 5): {action_label(action)}, Q^5 = {result.value[0]:.3f}")
print(f"argmax of the plain Q:  {action_label(greedy)}, Q = {result.root_q[0, greedy]:.3f}")

# %% [markdown]
# The tree of this decision. Every node is a planned state (coloured by its backed-up value, the
# $\max$ in eq. 25), every edge an expanded action with its blended value $Q^d$; the red path
# follows the best child at every level, so its first edge is the action taken. A cross marks a
# step that ends the episode (no bootstrap below it).

# %%
fig, ax = plt.subplots(figsize=(10.5, 5.5), layout="constrained")
plot_tree(result, ax=ax)
ax.set_title(f"eq. 25 search tree, w = 2, d = 5 ({tree_size(2, 5)} nodes)")
plt.show()

# %% [markdown]
# The same tree in space: where each branch puts the robot (dots, 0.25 s apart) while the
# predicted humans (dashed circles, fading with depth) walk on. The dotted circle is the robot at
# the end of the chosen path; the dotted line points at the goal.

# %%
fig, (ax_near, ax_far) = plt.subplots(1, 2, figsize=(11, 5.2), layout="constrained")
plot_tree_in_space(result, ax=ax_near, window=1.8)
plot_tree_in_space(result, ax=ax_far, window=None)
ax_far.set_title("the whole scene", fontsize=9)
plt.show()

# %% [markdown]
# ## Eq. 25 by hand at the root
# The root's two expanded actions: their plain $Q$, the predicted step's reward $r$, the value of
# the child (its own blend at $d = 4$, maximised over its two children), and the blend
# $\frac15 Q + \frac45 (r + \bar\gamma V)$ against the planner's number.

# %%
root, children = result.tree[0], result.tree[1]
d = len(result.tree)
print(f"{'action':>18s} | {'Q':>7s} | {'r':>7s} | {'V(child)':>8s} | {'by hand':>8s} | {'planner':>8s}")
for k in range(children.q.shape[1]):
    a = int(children.action[0, k])
    q_plain, r = result.root_q[0, a].item(), children.reward[0, k].item()
    future = 0.0 if children.terminal[0, k] else policy.gamma_bar * children.value[0, k].item()
    by_hand = q_plain / d + (d - 1) / d * (r + future)
    print(f"{action_label(a):>18s} | {q_plain:7.3f} | {r:7.3f} | {children.value[0, k].item():8.3f} | "
          f"{by_hand:8.3f} | {children.q[0, k].item():8.3f}")
    assert abs(by_hand - children.q[0, k].item()) < 1e-5
print("path of node indices, root to leaf:", chosen_path(result))

# %% [markdown]
# ## d = 1 is argmax Q
# With $d = 1$ nothing is expanded and eq. 25 is just $Q^1 = Q$, whatever the width. Over 64 states
# of ORCA test episodes (no memory: each state taken as an episode start):

# %%
# NBVAL_CHECK_OUTPUT
records = run_episodes(make_policy("orca", config), config, 8, record=True)
states_robot, states_humans = np.concatenate(records.robot_path), np.concatenate(records.human_path)
pick = np.random.default_rng(0).choice(len(states_robot), 64, replace=False)
scenes_robot = torch.as_tensor(states_robot[pick], dtype=torch.float32)
scenes_humans = torch.as_tensor(states_humans[pick], dtype=torch.float32)


def plan_scenes(width, depth):
    return plan(policy.q_fn, policy.predictor, policy.reward_fn, scenes_robot, scenes_humans, width=width,
                depth=depth, gamma_bar=policy.gamma_bar, keep_tree=False)


for width in (1, 2, 4):
    flat = plan_scenes(width, 1)
    same = (flat.action == flat.root_q.argmax(-1)).sum().item()
    print(f"w = {width}, d = 1: {same} of {len(pick)} decisions are argmax Q, "
          f"Q^1 == Q: {torch.equal(flat.q, flat.root_q)}")

# %% [markdown]
# Deeper searches overrule the network's first choice in some of these states (how often depends
# on the weights):

# %%
for depth in (2, 3, 5):
    deep = plan_scenes(2, depth)
    changed = (deep.action != deep.root_q.argmax(-1)).sum().item()
    print(f"w = 2, d = {depth}: {changed} of {len(pick)} decisions differ from argmax Q")

# %% [markdown]
# ## Cost: latency as w and d grow
# One decision (batch 1, one torch thread) for each width and depth, median of several calls
# timed with `time.perf_counter`. The number of nodes grows as $w^{d-1}$, but each level is one
# batched network call, so for small trees the time grows mostly with $d$. (Timings depend on the
# machine and its load; nbval does not check them.)

# %%
repeats = settings.fast_or(30, 5)
print(f"{'w':>2s} {'d':>2s} {'nodes':>6s} {'median':>9s}  action")
for width in (1, 2, 3, 4):
    for depth in (1, 2, 3, 4, 5):
        timings = []
        for k in range(repeats + 1):
            start = time.perf_counter()
            decision = plan_decision(policy, robot, humans, width, depth, hidden=memory, keep_tree=False)
            if k:  # the first call warms up
                timings.append(time.perf_counter() - start)
        print(f"{width:2d} {depth:2d} {tree_size(width, depth):6d} {1e3 * np.median(timings):6.2f} ms  "
              f"{action_label(int(decision.action[0]))}")

# %% [markdown]
# ## Explore
# `planning_view` draws one decision (tree, branches in space, the root's Q map) and times it; it
# returns the figure and the numbers it shows. `planning_explorer` puts sliders over $w$ and $d$
# around it: watch the chosen action (red ring in the Q map) move away from the network's argmax
# (star) as the search deepens. (The sliders need a live kernel: until the cell has run, a line of text such as `VBox(children=(HBox(...` stands where the sliders will be.)

# %%
fig, numbers = planning_view(policy, robot, humans, width=2, depth=5, hidden=memory)
print({k: round(v, 4) if isinstance(v, float) else v for k, v in numbers.items() if k not in ("q", "root_q")})

# %%
planning_explorer(policy, robot, humans, hidden=memory, max_width=4, max_depth=6)

# %% [markdown]
# ## Does foresight pay?
# The same test episodes with and without the search ($d = 1$, plain argmax Q). With random
# weights the comparison means nothing; with the shipped checkpoint it is a small version of the
# paper's "Action" ablation (`benchmarks/bench_eval.py` times the full 500 episodes).

# %%
episodes = settings.fast_or(100, 20)
rows = {}
for depth in (1, 5):
    start = time.perf_counter()
    metrics = compute_metrics(run_episodes(mibe_policy(width=2, depth=depth), config, episodes))
    rows[f"MIBE w=2 d={depth}"] = metrics
    print(f"d = {depth}: {episodes} episodes in {time.perf_counter() - start:.1f} s")
print(format_table(rows))
greedy, planned = rows["MIBE w=2 d=1"], rows["MIBE w=2 d=5"]
for key, label in (("success_rate_ci", "success"), ("nav_time_ci", "navigation time")):
    (a_lo, a_hi), (b_lo, b_hi) = greedy[key], planned[key]
    overlap = a_lo <= b_hi and b_lo <= a_hi
    print(f"{label}: the 95% intervals {'overlap' if overlap else 'do not overlap'}")

# %% [markdown]
# How to read it: where the two rows' intervals overlap (the last lines say), these crowds cannot
# tell the search from the plain argmax, whatever the two point estimates say. Telling them apart
# takes the campaign's design: the same 500 test crowds for both, three training seeds, and the
# paired interval of the difference. That is the "+Action" row of Tables 3-4, read in notebook 12.

# %% [markdown]
# ## Summary
# * Eq. 25 blends the network's Q with the planned reward and the best expanded child, weights
#   $\frac1d$ and $\frac{d-1}{d}$ at remaining depth $d$; the root's best expanded action is taken.
# * The tree has $\sum_{l<d} w^l$ nodes, evaluated in $d$ batched network calls; the crowd is
#   predicted once per level because it does not react to the robot.
# * $d = 1$ is exactly the argmax of the plain Q, for any width.
# * Depth costs more than width for small trees: each extra level is another sequential network
#   call.

# %% [markdown]
# ## Exercises
# 1. **One blend of eq. 25.** Write `eq25_blend(q, reward, child_value, depth, gamma_bar, terminal)`:
#    $Q^d = \frac1d Q + \frac{d-1}{d}(r + \bar\gamma V)$ at remaining depth $d$, the future dropped
#    when the step ends the episode. `check_eq25_blend` checks it on hand-computed and random edges.
# 2. Count the cost: wrap `policy.q_fn` so that it records the rows it is asked for, plan one
#    decision at $w = 3$, $d = 4$ and check that it evaluates $\sum_{l<4} 3^l = 40$ states in 4 calls.
# 3. SG-D3QN's code blends with fixed halves instead (`plan(..., blend="half")`). Check the
#    docstring's claim that the two readings agree at $d = 2$, and see that they differ at $d = 3$.

# %%
from mibe_lab.exercises import check_eq25_blend, solutions


def eq25_blend(q, reward, child_value, depth, gamma_bar, terminal):
    raise NotImplementedError  # your code here


passed = check_eq25_blend(eq25_blend)

# %% [markdown]
# ### Solution
# A worked answer is `mibe_lab.exercises.solutions.eq25_blend`; the hidden cell below checks it with the same checker (expand it once you have tried).

# %% jupyter={"source_hidden": true}
# NBVAL_CHECK_OUTPUT
assert check_eq25_blend(solutions.eq25_blend)
# 2. and 3.
rows_seen = []


def counting_q_fn(robot_, humans_, mask_, hidden_):
    rows_seen.append(robot_.shape[0])
    return policy.q_fn(robot_, humans_, mask_, hidden_)


r0, h0 = (torch.as_tensor(x[None], dtype=torch.float32) for x in (robot, humans))
plan(counting_q_fn, policy.predictor, policy.reward_fn, r0, h0, width=3, depth=4,
     gamma_bar=policy.gamma_bar, hidden=memory)
assert rows_seen == [1, 3, 9, 27] and sum(rows_seen) == tree_size(3, 4) == 40


def blended(depth, blend):
    return plan(policy.q_fn, policy.predictor, policy.reward_fn, r0, h0, width=2, depth=depth,
                gamma_bar=policy.gamma_bar, hidden=memory, blend=blend).q


assert torch.allclose(blended(2, "paper"), blended(2, "half"), atol=1e-6)
assert not torch.allclose(blended(3, "paper"), blended(3, "half"), atol=1e-6)
print("all checks passed")
