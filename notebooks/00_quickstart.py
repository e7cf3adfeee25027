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
# # 00 · Quickstart: a robot among pedestrians who cannot see it
#
# **What you will learn:** what the package is, how a scene, a policy and an evaluation fit together, and where each lesson goes. **Needs:** nothing but Python and basic RL. **Time:** about 25 minutes.
#
# This package reproduces **MIBE-DRL** (*model inductive bias enhanced deep reinforcement learning*)
# and the methods it is compared with, in a CrowdNav-compatible simulator. This first notebook runs
# the simulator, watches an episode and evaluates the model-driven baseline, ORCA.
#
# **The task** (paper, "Problem formulation"). A robot of radius $r_0 = 0.3$ m starts at $(0, -4)$
# and must reach $(0, 4)$. Pedestrians (radius $r_i = 0.3$ m) walk with ORCA among themselves, but
# the robot is *invisible* to them: they never give way. The joint state is
# $s^t = [s_0^t, s_1^t, \dots, s_N^t]$ with the robot state (eq. 1)
# $s_0^t = [p_0^t, v_0^t, r_0, g^t, v_{pref}, \theta_0^t]$ and each human's state (eq. 2)
# $s_i^t = [p_i^t, v_i^t, r_i]$. In the library these are arrays `robot (B, 9)` and
# `humans (B, N, 5)`: `B` episodes are always simulated at once.
#
# **The map of the course.** MIBE-DRL adds three *inductive biases* to a deep Q-learner, and the
# paper's ablation (lesson 12) switches them on one at a time:
#
# | bias | what it is | equations | lessons |
# |---|---|---|---|
# | **Network** | the multi-interaction network: angular pedestrian grid, GRU memory, graph attention | eq. 5-11 | 04, 05, 06, 07 |
# | **Reward** | the APF direction reward on top of the position reward | eq. 12-24 | 02, 03 |
# | **Action** | a tree search over the learned Q values | eq. 25 | 08 |
#
# Around them: the simulator (01), the training loop (09), the six methods it is compared with
# (10), the evaluation and the verdict (11), the ablation (12), and two questions beyond the paper:
# a safety shield (13) and real crowds (14).

# %%
# %matplotlib inline
import matplotlib.pyplot as plt
import numpy as np

from mibe_lab import settings
from mibe_lab.config import scenario_config
from mibe_lab.evaluate import compute_metrics, format_table, run_case, run_episodes
from mibe_lab.naming import checkpoint_path
from mibe_lab.policies import make_policy
from mibe_lab.sim.crowd import CrowdSim
from mibe_lab.state import HUMAN_FIELDS, ROBOT_FIELDS
from mibe_lab.viz.notebook import compact_figures
from mibe_lab.viz.trajectories import animate_episode, plot_trajectory, save_gif

compact_figures()  # small inline PNGs: an 80-dpi, 256-colour palette

print("fast mode:", settings.FAST)

# %% [markdown]
# ## A trained MIBE-DRL robot
# Before any detail, the end product: the shipped MIBE-DRL checkpoint (`data/checkpoints/
# general_dense/mibe.pt`, trained with `mibe-lab train`) driving the robot through the first test
# crowd of the general dense scene, with its tree search. The rest of the course builds every part
# of it.

# %%
general = scenario_config("general_dense")
mibe = make_policy("mibe", general, checkpoint=checkpoint_path("general_dense", "mibe"))
trained = run_case(mibe, general, 0)
ax = plot_trajectory(trained.robot_path[0], trained.human_path[0], trained.turning_points[0],
                     title=f"MIBE-DRL, test case 0: {trained.outcome[0]} in {trained.time[0]:.2f} s")
plt.show()

# %% [markdown]
# ## The scenes
# Three presets. The paper's **general dense** scene has 5 circle-crossing humans who pick a new
# goal anywhere in the 10 x 10 m square when they arrive (the old goal is a *turning point*);
# **dense** adds 5 square-crossing humans; **crowdnav_classic** is the CrowdNav/SARL papers' setting
# where humans stop at their goals.

# %%
# NBVAL_CHECK_OUTPUT
for name in ("general_dense", "dense", "crowdnav_classic"):
    c = scenario_config(name)
    print(f"{name:17s} humans={c.num_humans:2d} time_limit={c.time_limit:.0f} s "
          f"stop_at_goal={c.humans_stop_at_goal} dt={c.time_step} s")
print("robot fields:", ROBOT_FIELDS)
print("human fields:", HUMAN_FIELDS)

# %% [markdown]
# ## Stepping the simulator by hand
# `CrowdSim` holds `B` episodes as arrays. `reset(seeds)` places each crowd from its own seed, so a
# crowd never depends on the batch it is simulated in. `step(robot_velocity)` moves the humans with
# ORCA (they ignore the robot), moves the robot, and reports the step's events.

# %%
# NBVAL_CHECK_OUTPUT
config = scenario_config("general_dense")
sim = CrowdSim(config, batch_size=2)
sim.reset(seeds=[2_000_000, 2_000_001])
events = sim.step(np.array([[0.0, 1.0], [0.0, 1.0]]))  # both robots walk straight at 1 m/s
print("robot after one step:", np.round(sim.robot[0, :2], 3))
print("min separation (m):", np.round(events.min_separation, 3))
print("collision:", events.collision, "success:", events.success)

# %% [markdown]
# ## ORCA as the robot's policy
# ORCA (*optimal reciprocal collision avoidance*) assumes every agent takes half of the avoidance
# effort. Here the humans take none, so the robot's half is not enough, which is why this
# model-driven baseline collides so often. Let us record one test episode and draw it in the paper's
# style: the robot in black, humans in colour, circles every second, time labels every 4 s, a
# pentagon at each start, a square at each turning point.

# %%
orca = make_policy("orca", config)
records = run_episodes(orca, config, episodes=4, record=True)
print(records.outcome, records.time)

# %%
case = int(np.argmax(records.outcome == "success")) if (records.outcome == "success").any() else 0
ax = plot_trajectory(records.robot_path[case], records.human_path[case],
                     records.turning_points[case], title=f"ORCA, test case {case}")
plt.show()

# %% [markdown]
# The same episode as an animation. `save_gif` writes it once to `data/figures` (a small GIF that any viewer plays, no JavaScript), and the notebook shows the file instead of storing it:

# %%
gif = settings.DATA_DIR / "figures/00_orca_episode.gif"
if not gif.exists():  # written once; delete the file to draw it again
    anim = animate_episode(records.robot_path[case], records.human_path[case], records.turning_points[case])
    save_gif(anim, gif, dpi=60)
print(f"ORCA, test case {case}: {gif.relative_to(settings.DATA_DIR.parent)}")

# %% [markdown]
# ![ORCA driving the robot through the test case printed above, animated](../data/figures/00_orca_episode.gif)

# %% [markdown]
# ## Evaluating ORCA
# `run_episodes` plays fixed-seed *test* episodes (seed $2{,}000{,}000 + i$ for episode $i$) so every
# method meets the same crowds. The paper reports 500; in fast mode we play 50. Rates carry 95%
# Wilson intervals (below); navigation time is the mean over successes; the safety rate is the fraction of
# steps in which every human stays farther than $d_{safe} = 0.2$ m.
#
# **The Wilson interval.** A rate $\hat p = k/n$ from $n$ episodes is uncertain. The textbook interval
# $\hat p \pm z\sqrt{\hat p(1-\hat p)/n}$ (Wald) collapses to a point at $k = 0$ or $k = n$ and can leave
# $[0, 1]$. The Wilson score interval (Wilson 1927) holds every rate $p$ that a $z$-test would not
# reject given $k$, which gives
#
# $$\frac{\hat p + \frac{z^2}{2n} \pm z\sqrt{\frac{\hat p(1-\hat p)}{n} + \frac{z^2}{4n^2}}}{1 + \frac{z^2}{n}},
# \qquad z = 1.96 \text{ for } 95\%:$$
#
# always inside $[0, 1]$, never empty, and close to Wald's when $n\hat p$ is large. At 500 episodes a
# rate of 0.43 is known to about $\pm 0.043$ (`mibe_lab.stats.wilson_interval`).

# %%
episodes = settings.fast_or(500, 50)
table = {}
for name in ("general_dense", "crowdnav_classic"):
    c = scenario_config(name)
    table[f"ORCA / {name}"] = compute_metrics(run_episodes(make_policy("orca", c), c, episodes))
print(f"{episodes} test episodes")
print(format_table(table))

# %% [markdown]
# For comparison, the SARL paper reports ORCA at **0.43** success and **10.86 s** in the classic
# setting over 500 episodes; `make reproduce` prints our 500-episode numbers.
#
# ## Summary
# * States are arrays: `robot (B, 9)`, `humans (B, N, 5)`; `B` episodes step at once.
# * Humans run ORCA among themselves and cannot see the robot.
# * Episodes end on collision (closest approach *during* the step), success (within the robot
#   radius of the goal) or timeout.
# * ORCA as a robot policy collides often here because reciprocity is broken.

# %% [markdown]
# ## Exercises
# 1. **The Wilson interval.** Write `wilson_interval(successes, trials)` returning `(low, high)` for
#    $z = 1.96$ (the formula above). `check_wilson_interval` compares it with the library on hand-made
#    and random cases and says what is wrong.
# 2. **Padding.** CrowdNav's imitation demonstrator pads ORCA's radius with a *safety space* of
#    0.15 m. Build `make_policy("orca", config, safety_space=0.15)` and evaluate it on 50 episodes.
#    Does it collide less?

# %%
from mibe_lab.exercises import check_wilson_interval, solutions


def wilson_interval(successes, trials):
    raise NotImplementedError  # your code here


passed = check_wilson_interval(wilson_interval)

# %% [markdown]
# ### Solution
# A worked answer is `mibe_lab.exercises.solutions.wilson_interval`; the hidden cell below checks it with the same checker (expand it once you have tried).

# %% jupyter={"source_hidden": true}
# NBVAL_CHECK_OUTPUT
assert check_wilson_interval(solutions.wilson_interval)
# 2. padding
padded = make_policy("orca", config, safety_space=0.15)
m_pad = compute_metrics(run_episodes(padded, config, 50))
m_raw = compute_metrics(run_episodes(make_policy("orca", config), config, 50))
print(f"collision rate: plain {m_raw['collision_rate']:.2f}, padded {m_pad['collision_rate']:.2f}")
assert m_pad["collision_rate"] <= m_raw["collision_rate"], "padding should not add collisions here"
