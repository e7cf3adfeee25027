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
# # 15 · What the policies learned
#
# **What you will learn:** how the trained MIBE-DRL and SG-DQN move on the same crowd, where along
# the route MIBE-DRL slows down and why, what its attention follows over a whole episode, and where
# each method fails. **Needs:** lessons 07, 11 and 12. **Time:** about 25 minutes.
#
# The tables of lessons 11 and 12 say how often and how fast; this lesson shows *how*. Every picture
# comes from the shipped checkpoints acting on the test crowds the tables use, and every choice of
# crowd is made in code from the stored outcomes.

# %%
# %matplotlib inline
import matplotlib.pyplot as plt
import numpy as np
import torch

from mibe_lab import settings
from mibe_lab.config import LEARNED_METHODS, scenario_config
from mibe_lab.evaluate import run_case
from mibe_lab.exercises import check_slow_share, solutions
from mibe_lab.naming import checkpoint_path
from mibe_lab.policies import make_policy
from mibe_lab.results.behaviour import behaviour_rows
from mibe_lab.results.gallery import first_failures
from mibe_lab.viz.learned_plot import episode_attention, plot_episode_attention, plot_speed_profiles
from mibe_lab.viz.notebook import compact_figures
from mibe_lab.viz.trajectories import animate_episode, plot_comparison, save_gif

compact_figures()  # small inline PNGs: an 80-dpi, 256-colour palette
torch.set_num_threads(1)
config = scenario_config("general_dense")
policies = {m: make_policy(m, config, checkpoint=checkpoint_path("general_dense", m)) for m in LEARNED_METHODS}
policies["mibe_position"] = make_policy("mibe", config, checkpoint=checkpoint_path("general_dense", "mibe_position"))
print("fast mode:", settings.FAST)

# %% [markdown]
# ## MIBE-DRL and SG-DQN on one crowd
# Test crowd 0 of general dense, the crowd of Fig. 7, for the two methods the tables put closest:
# SG-DQN, the fastest safe baseline, and MIBE-DRL. Each animation is written once to
# `data/figures` (a small GIF any viewer plays).

# %%
case = 0
runs = {m: run_case(policies[m], config, case) for m in ("sg_dqn", "mibe")}
for method, records in runs.items():
    gif = settings.DATA_DIR / f"figures/15_{method}_case{case}.gif"
    if not gif.exists():  # written once; delete the file to draw it again
        anim = animate_episode(records.robot_path[0], records.human_path[0], records.turning_points[0])
        save_gif(anim, gif, dpi=60)
    print(f"{method}: {records.outcome[0]} in {records.time[0]:.2f} s -> {gif.relative_to(settings.DATA_DIR.parent)}")

# %% [markdown]
# ![SG-DQN on test crowd 0 of general dense, animated](../data/figures/15_sg_dqn_case0.gif)
# ![MIBE-DRL on test crowd 0 of general dense, animated](../data/figures/15_mibe_case0.gif)
#
# ## Speed along the route
# Each route cut into tenths of the distance covered, and the robot's mean speed in each: on the
# same crowd, MIBE-DRL, the same network trained without the direction reward (`mibe_position`,
# lesson 12) and SG-DQN. The shipped behaviour table (`data/results/behaviour_general_dense.md`)
# gives the same measures over all 500 crowds and three seeds; the cell prints its rows for these
# three.

# %%
runs["mibe_position"] = run_case(policies["mibe_position"], config, case)
fig, ax = plt.subplots(figsize=(6, 3.5), layout="constrained")
plot_speed_profiles(ax, {m: runs[m].robot_path[0] for m in ("mibe", "mibe_position", "sg_dqn")})
ax.set_title(f"test crowd {case}: speed in each tenth of the route")
plt.show()
behaviour = behaviour_rows("general_dense")
for row in ("mibe", "mibe_position (tree search)", "sg_dqn"):
    b = behaviour[row]
    print(f"{row:28s} mean speed {b['mean_speed_mean']:.2f} m/s, slow steps {b['slow_fraction_mean']:.3f}, "
          f"first third of the route {b['first_third_time_mean']:.2f} s (500 crowds, mean over seeds)")

# %% [markdown]
# Lesson 03 showed why: eq. 17 charges the heading on every step whatever the speed, and with the
# paper's constants the APF force points almost at the goal, so where a person stands between the
# robot and its goal, going around costs direction reward and waiting costs little. The network
# trained on the position reward alone has no such cost and keeps its speed.
#
# ## What the attention follows over an episode
# The robot's weights on each human in the second attention layer (eq. 10) at every step of
# MIBE-DRL's episode, each computed from the window of states the policy acted on
# (`viz.learned_plot.episode_attention`).

# %%
weights = episode_attention(policies["mibe"].net, runs["mibe"].robot_path[0], runs["mibe"].human_path[0])
robot, humans = runs["mibe"].robot_path[0], runs["mibe"].human_path[0]
gap = np.hypot(*(humans[..., :2] - robot[:, None, :2]).transpose(2, 0, 1)) - humans[..., 4] - robot[:, None, 4]
fig, (heat, near) = plt.subplots(2, 1, figsize=(7, 5), sharex=True, layout="constrained")
plot_episode_attention(heat, weights, config.time_step)
for i in range(gap.shape[1]):
    near.plot(np.arange(len(gap)) * config.time_step, gap[:, i], label=f"human {i + 1}")
near.set(xlabel="time (s)", ylabel="surface distance (m)")
near.legend(fontsize=7, ncol=5)
plt.show()
top = weights[:, -1].argmax(1)
print(f"the most attended human is the nearest at {np.mean(top == gap.argmin(1)):.0%} of the {len(top)} states")

# %% [markdown]
# Compare the two panels: the cell prints how often the most attended human is the nearest one.
# Lesson 07 discussed why the two need not agree (the weights come from each human's remembered
# motion and its neighbours, not from the distance now, and they are proportions in a mixture).
#
# ## Where each method fails
# For each learned method, the first test crowd (of the 500) its shipped seed-0 run did not solve,
# chosen from the stored outcomes (`results.gallery.first_failures`), replayed live.

# %%
failures = first_failures("general_dense", list(LEARNED_METHODS))
gallery = {}
for method, (crowd, outcome) in failures.items():
    records = run_case(policies[method], config, crowd)
    same = "" if records.outcome[0] == outcome else f", stored {outcome}"
    gallery[f"{method}, crowd {crowd}{same}"] = (
        records.robot_path[0], records.human_path[0], records.turning_points[0])
missing = [m for m in LEARNED_METHODS if m not in failures]
print("solved every test crowd:", ", ".join(missing) if missing else "none")
fig = plot_comparison(gallery, ncols=3, dt=config.time_step)
plt.show()

# %% [markdown]
# Read the gallery with the tables' rates in mind: a method whose first failure comes late solved
# many crowds first. The replayed outcome should repeat the stored one; where the two differ, a
# near-tie between two actions went the other way on this CPU (lesson 11, `results.portability`).
#
# ## Exercise: how much of a route is creeping?
# Write `slow_share(robot_path)`: the share of an episode's steps whose executed speed
# (`robot_path[1:, 2:4]`) is below 0.3 m/s, the behaviour table's `slow_fraction`.
# `check_slow_share` checks it; then apply it to the three runs above.

# %%
def slow_share(robot_path):
    raise NotImplementedError  # your code here


passed = check_slow_share(slow_share)

# %% [markdown]
# ### Solution
# A worked answer is `mibe_lab.exercises.solutions.slow_share`; the hidden cell below checks it with
# the same checker and applies it to the three runs of the crowd above (expand it once you have tried).

# %% jupyter={"source_hidden": true}
assert check_slow_share(solutions.slow_share)
for method in ("mibe", "mibe_position", "sg_dqn"):
    print(f"{method:14s} slow share on crowd {case}: {solutions.slow_share(runs[method].robot_path[0]):.3f}")

# %% [markdown]
# ## Summary
# * The animations show MIBE-DRL and SG-DQN on the same crowd, step by step.
# * MIBE-DRL slows down where the direction reward makes going around costly; the same network
#   trained without it keeps its speed (the speed profile, and the behaviour table over every crowd
#   and seed, printed above).
# * Its second attention layer follows some humans more than others over an episode, not always the
#   nearest: read the weights as what the network mixes.
# * The first failure of each method, chosen in code, is a place to start reading its mistakes.
