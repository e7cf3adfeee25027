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
# # 03 · The reward system (eq. 18-24)
#
# **What you will learn:** every term of MIBE-DRL's reward (eq. 18-24) along recorded episodes, against CrowdNav's and SG-D3QN's rewards, and what a reward teaches. **Needs:** lesson 02. **Time:** about 25 minutes.
#
# MIBE-DRL rewards each step with two parts: the **direction reward** of notebook 02, which judges
# the direction the robot moved in, and a **position reward**, which judges where it got to. Here we
# take recorded ORCA episodes, score every step with every term, and put the paper's reward next to
# those of CrowdNav/SARL/RGL and SG-D3QN on exactly the same steps.
#
# **Position reward.** A goal-guidance term (eq. 18) pays $\varsigma$ on arrival and otherwise the
# progress made towards the goal:
#
# $$r_{goal}^t = \begin{cases}\varsigma & \text{if } d_g \le 0\\
#   \vartheta\,(d_g^{t-1}-d_g^t) & \text{otherwise}\end{cases}$$
#
# An obstacle-avoidance term (eq. 19) $r_{avoi}^t = r_{coll}^t + r_{safe}^t$ penalises a collision
# (eq. 20) and every pedestrian inside the social distance $d_{safe}$ (eq. 21-22):
#
# $$r_{coll}^t = \begin{cases}\tau & \text{if } d_i^t \le 0\\ 0 & \text{otherwise}\end{cases}\qquad
#   r_{safe}^t = \sum_{i=1}^N f(d_i^t),\quad f(d_i^t) = \begin{cases} d_i^t - d_{safe} & d_i^t \le d_{safe}\\ 0 & \text{otherwise}\end{cases}$$
#
# **Total.** $r_{loca}^t = r_{goal}^t + r_{avoi}^t$ (eq. 23) and $r^t = r_{dire}^t + r_{loca}^t$
# (eq. 24). Paper constants: $\varsigma = 1$, $\vartheta = 0.1$, $\tau = -0.25$, $d_{safe} = 0.2$ m,
# $\zeta = 0.1$.

# %%
# %matplotlib inline
import dataclasses

import numpy as np
from IPython.display import display

from mibe_lab.config import RewardConfig, scenario_config
from mibe_lab.evaluate import run_episodes
from mibe_lab.inductive_bias.rewards import TERMS, reward_terms
from mibe_lab.policies import make_policy
from mibe_lab.sim.events import step_events
from mibe_lab.viz.notebook import compact_figures
from mibe_lab.viz.reward_plot import REWARD_KINDS_SHOWN, episode_reward_terms, reward_explorer, reward_view

compact_figures()  # small inline PNGs: an 80-dpi, 256-colour palette

# %% [markdown]
# ## Recorded episodes
# Six fixed-seed test episodes of ORCA in the `general_dense` scene, with every state recorded
# (`robot_path` `(T + 1, 9)`, `human_path` `(T + 1, N, 5)` per episode). ORCA is a convenient
# source of varied steps: it succeeds, brushes past people and collides.

# %%
# NBVAL_CHECK_OUTPUT
config = scenario_config("general_dense")
dt = config.time_step
records = run_episodes(make_policy("orca", config), config, 6, record=True)
for i, (outcome, steps) in enumerate(zip(records.outcome, records.steps, strict=True)):
    print(f"episode {i}: {outcome:9s} after {steps:3d} steps, "
          f"closest approach {records.min_separation[i]:+.2f} m")

# %% [markdown]
# ## One step, by hand
# The reward is a pure function of the state before and after a step and of the step's events.
# `step_events` finds them from the two states, as the simulator does: $d_i$ is the closest
# surface-to-surface distance *during* the step (robot and humans move in straight lines), so the
# reward and the collision check always agree.

# %%
# NBVAL_CHECK_OUTPUT
episode = int(np.flatnonzero(records.outcome == "success")[0])
robot_path, human_path = records.robot_path[episode], records.human_path[episode]
k = int(np.argmin([step_events(robot_path[j:j + 1], human_path[j:j + 1], robot_path[j + 1:j + 2],
                               human_path[j + 1:j + 2]).min_separation[0]
                   for j in range(len(robot_path) - 1)]))  # the step of closest approach
before, after = slice(k, k + 1), slice(k + 1, k + 2)
events = step_events(robot_path[before], human_path[before], robot_path[after], human_path[after])
terms = reward_terms(RewardConfig(), robot_path[before], human_path[before], robot_path[after],
                     human_path[after], events, dt)
print(f"episode {episode}, step {k}: d_i =", np.round(events.separation[0], 3), "m")
for name in TERMS:
    print(f"  {name:9s} {terms[name][0]:+.4f}")

# %% [markdown]
# How the equations are read (`rewards` module docstring, each choice tested):
# * **$d_i$** is `events.separation`, the closest approach during the step; collision
#   ($d_i \le 0$) and arrival are the simulator's events, decided once.
# * **Collision steps score exactly $\tau$** in the position reward: eq. 19 literally adds
#   $r_{safe}$ too, but a negative $d_i$ is a penetration depth, not a social distance, and the
#   CrowdNav family penalises a collision with the constant alone. The direction term still applies.
# * **Safety** sums over *all* humans within $d_{safe}$, also on the arrival step.
# * **Timeout** has no reward of its own.
#
# ## Every term along an episode
# `episode_reward_terms` does the same for all $T$ steps of an episode at once (they form a batch).
# Left: the MIBE terms along the successful episode. The progress term pays a steady
# $\vartheta v \, \Delta t \approx 0.025$ per step at full speed, the safety term dips when someone
# comes within 0.2 m, the direction term charges the steps taken away from the APF's direction,
# and arrival pays $\varsigma = 1$. Right: the three reward systems on the same steps.

# %%
fig, drawn = reward_view(records, episode=episode, dt=dt)
display(fig)

# %% [markdown]
# A collision episode: the last step scores $\tau = -0.25$ in the position reward (plus its
# direction term), and the episode ends there.

# %%
collided = int(np.flatnonzero(records.outcome == "collision")[0])
fig, _ = reward_view(records, episode=collided, dt=dt)
display(fig)

# %% [markdown]
# ## Three reward systems, same steps
# * **CrowdNav** (CADRL, SARL, RGL): success 1, collision -0.25, otherwise
#   $(d_{min} - 0.2) \cdot 0.5\,\Delta t$ when closer than 0.2 m, else **nothing**: a sparse signal.
# * **SG-D3QN**: success 0.25, collision -0.25, progress $0.2\,(d_g^{t-1} - d_g^t)$ and the sum of
#   $(d_i - 0.2)$ over close humans, all added up on every step.
# * **MIBE** (eq. 24): progress, safety and collision like SG-D3QN with its own constants, plus the
#   direction term on every step.
#
# Undiscounted returns of each episode under each system:

# %%
# NBVAL_CHECK_OUTPUT
print(f"{'episode':8s} {'outcome':10s}" + "".join(f"{kind:>10s}" for kind in REWARD_KINDS_SHOWN)
      + f"{'r_dire':>10s}")
for i, outcome in enumerate(records.outcome):
    base = RewardConfig()
    row = {kind: episode_reward_terms(dataclasses.replace(base, kind=kind), records.robot_path[i],
                                      records.human_path[i], dt, timed_out=outcome == "timeout")
           for kind in REWARD_KINDS_SHOWN}
    print(f"{i:<8d} {outcome:10s}" + "".join(f"{row[kind]['total'].sum():+10.3f}" for kind in row)
          + f"{row['mibe']['direction'].sum():+10.3f}")

# %% [markdown]
# Read the `mibe` column against the outcomes: the cell below compares the best successful episode
# with the best collision, from the same returns.

# %%
# NBVAL_CHECK_OUTPUT
config = RewardConfig()
returns = [episode_reward_terms(config, records.robot_path[i], records.human_path[i], dt,
                                timed_out=o == "timeout")["total"].sum() for i, o in enumerate(records.outcome)]
won = max((i for i, o in enumerate(records.outcome) if o == "success"), key=lambda i: returns[i])
hit = max((i for i, o in enumerate(records.outcome) if o == "collision"), key=lambda i: returns[i])
print(f"best success: episode {won}, {records.time[won]:.2f} s, return {returns[won]:+.3f}")
print(f"best collision: episode {hit}, after {records.time[hit]:.2f} s, return {returns[hit]:+.3f}")
print(f"a success scores below an early collision: {returns[won] < returns[hit]}; the collision "
      f"penalty tau = {config.tau}, a step's direction cost at most zeta = {config.zeta}")

# %% [markdown]
# **Under eq. 24 an ORCA robot that arrives scores below one that crashes early.** The collision
# penalty $\tau$ is paid once; the direction cost is paid on every step the robot's heading leaves
# the APF direction, so a long route off the field costs more than a short one into a person.
# A learner that maximises this return is paid
# less to arrive than to keep its heading on the field, step after step: it learns to move *with*
# the field, and where the field points into people, to slow down and wait rather than go around.
# That is what the trained MIBE-DRL does (lesson 12's behaviour table and the README's diagnosis
# measure it), and what the direction study (`mibe_lab.train.direction_study`) varies.
#
# The direction term dominates ORCA's MIBE returns. Per step it can cost up to $\zeta = 0.1$, four
# times the progress a full-speed step earns ($\vartheta \cdot 1 \cdot 0.25 = 0.025$), and ORCA
# does not follow the APF: with $\delta = \phi = 1$ the $1/d_i^3$ push of a pedestrian 0.5 m away
# is as strong as the pull of a goal 6.7 m away, so near people the APF's direction swings far from
# the goal while ORCA keeps heading for it. A policy trained on eq. 24 learns to move with the field
# instead.

# %%
# NBVAL_CHECK_OUTPUT
for d in (2.0, 1.0, 0.5, 0.2):
    push = 1.0 * (1 / d - 1 / 3.0) / d**2  # |eq. 15| with phi = 1, d_huma = 3 m
    print(f"surface distance {d:3.1f} m: |F_repu| = {push:6.2f} = pull of a goal {push:6.2f} m away")

# %% [markdown]
# ## Explore
# Pick an episode and change $\zeta$, $\vartheta$, $\tau$ and $d_{safe}$ (shared by all three
# systems). (The sliders need a live kernel:
# until the cell has run, a line of text such as `VBox(children=(HBox(...` stands where the sliders will be.)

# %%
reward_explorer(records, dt)

# %% [markdown]
# ## Summary
# * The position reward (eq. 18-23) pays progress and arrival and charges collisions and intrusions
#   into the social distance; the direction reward (eq. 17) charges deviations from the APF
#   direction; the total is their sum (eq. 24).
# * Every term is a pure function of (state before, state after, events), so the simulator, the
#   planners and this notebook compute identical numbers.
# * Compared with CrowdNav's sparse reward, MIBE's is dense: every step carries progress and
#   direction information.

# %% [markdown]
# ## Exercises
# 1. **The safety term.** Write `safety_reward(separation, d_safe)`, eq. 21-22 for one step: the sum of
#    $d_i - d_{safe}$ over the humans with $d_i \le d_{safe}$. `check_safety_reward` compares it with
#    `rewards.safety_reward`.
# 2. With $\zeta = 0$ the MIBE reward equals the `mibe_position` ablation. Check it on every episode.
# 3. Along the successful episode, the progress terms add up to $\vartheta$ times the distance
#    gained before the arrival step. Check it.
# 4. On the collision step of a collision episode the position reward is exactly $\tau$. Check it.

# %%
from mibe_lab.exercises import check_safety_reward, solutions


def safety_reward(separation, d_safe):
    raise NotImplementedError  # your code here


passed = check_safety_reward(safety_reward)

# %% [markdown]
# ### Solution
# A worked answer is `mibe_lab.exercises.solutions.safety_reward`; the hidden cell below checks it with the same checker (expand it once you have tried).

# %% jupyter={"source_hidden": true}
# NBVAL_CHECK_OUTPUT
assert check_safety_reward(solutions.safety_reward)
# 2.-4.
for i in range(len(records.outcome)):
    paths = records.robot_path[i], records.human_path[i]
    no_dire = episode_reward_terms(RewardConfig(zeta=0.0), *paths, dt)["total"]
    position_only = episode_reward_terms(RewardConfig(kind="mibe_position"), *paths, dt)["total"]
    assert np.allclose(no_dire, position_only)
goal = episode_reward_terms(RewardConfig(), robot_path, human_path, dt)["goal"]
distance = np.linalg.norm(robot_path[:, 5:7] - robot_path[:, :2], axis=1)
assert np.isclose(goal[:-1].sum(), 0.1 * (distance[0] - distance[-2]))
position = episode_reward_terms(RewardConfig(), records.robot_path[collided],
                                records.human_path[collided], dt)["position"]
assert position[-1] == -0.25
print("all checks passed")
