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
# # 02 · The APF direction reward (eq. 12-17)
#
# **What you will learn:** the artificial potential field (eq. 12-16) and the direction reward built on it (eq. 17). **Needs:** lesson 00. **Time:** about 30 minutes.
#
# Most crowd-navigation rewards only look at *where* the robot is: near the goal is good, near a
# person is bad. MIBE-DRL adds a reward for *which way it moves*. A classical model, the
# **artificial potential field** (APF), already knows a sensible direction: the goal pulls, every
# pedestrian pushes. The direction of the resulting force is the APF's "expected direction", and
# the robot is penalised in proportion to how far its actual motion deviates from it.
#
# This notebook builds that reward piece by piece on a real scene, draws the force field, and
# lets you move the robot and turn the knobs.

# %%
# %matplotlib inline
import numpy as np
from IPython.display import display

from mibe_lab.config import RewardConfig, scenario_config
from mibe_lab.inductive_bias.apf import (
    CONTACT_EPS,
    attractive_force,
    direction_reward,
    motion_direction,
    repulsive_force,
    resultant_force,
    surface_distance,
)
from mibe_lab.policies import make_policy
from mibe_lab.rollout import reference_scene
from mibe_lab.viz.apf_plot import apf_explorer, apf_view, heading_rewards
from mibe_lab.viz.notebook import compact_figures

compact_figures()  # small inline PNGs: an 80-dpi, 256-colour palette

# %% [markdown]
# ## A scene
# The notebooks' reference scene, `mibe_lab.rollout.reference_scene()`: `general_dense` test crowd 0
# (seed $2{,}000{,}000$) after 8 steps (2 s) of the ORCA robot. We keep a single scene:
# `robot (1, 9)`, `humans (1, 5, 5)`.

# %%
# NBVAL_CHECK_OUTPUT
config = scenario_config("general_dense")
sim = reference_scene(config)
robot, humans = sim.robot.copy(), sim.humans.copy()
print("robot position", np.round(robot[0, :2], 2), "goal", robot[0, 5:7])
print("surface distance to each human (m):", np.round(surface_distance(robot, humans)[0], 2))

# %% [markdown]
# ## Potentials and forces
# The goal creates an attractive bowl and each pedestrian $i$ a repulsive hill that vanishes beyond
# the influence radius $d_{huma}$ (eq. 12-13):
#
# $$U_{attr}^t = \tfrac12\,\delta\,(d_g^t)^2,\qquad
#   U_{repu,i}^t = \begin{cases}\tfrac12\,\phi\left(\frac{1}{d_i^t}-\frac{1}{d_{huma}}\right)^2 & d_i^t\le d_{huma}\\
#   0 & d_i^t > d_{huma}\end{cases}$$
#
# The forces are the negative gradients (eq. 14-15) and the resultant is their sum (eq. 16):
#
# $$\mathbf F_{attr}^t = -\nabla U_{attr}^t = \delta\,(g-p_0),\qquad
#   \mathbf F_{repu,i}^t = \phi\left(\frac{1}{d_i^t}-\frac{1}{d_{huma}}\right)\frac{1}{(d_i^t)^2}\,\nabla d_i^t,\qquad
#   \mathbf F_{resu}^t = \mathbf F_{attr}^t + \sum_{i=1}^N \mathbf F_{repu,i}^t .$$
#
# The paper's defaults are $\delta = \phi = 1$, $d_{huma} = 3$ m, $\zeta = 0.1$ (`RewardConfig`).
#
# **How the equations are read** (the `apf` module docstring, each choice tested):
# * $d_i$ is the **surface-to-surface** distance $|p_0-p_i|-r_0-r_i$: the paper uses the same
#   symbol in eq. 20 (collision when $d_i\le 0$) and eq. 22, where only surface distances make
#   sense. So $d_{huma} = 3$ m is a surface distance too (3.6 m between centres).
#   $\nabla d_i$ is the unit vector from the human to the robot: the push points straight away.
# * **Contact**: $d_i$ is clamped at 1 cm inside the field, so overlap gives a huge but finite push
#   instead of a division by zero; a collision is punished by eq. 20 anyway.
# * **Notation slips**: eq. 14 prints the magnitude $-\delta d_g$; the gradient of eq. 12 is the
#   *vector* $\delta (g - p_0)$. Eq. 13/15 write $d_{huma}^t$; the radius is the constant $d_{huma}$.

# %%
# NBVAL_CHECK_OUTPUT
f_attr = attractive_force(robot)[0]
f_rep = repulsive_force(robot, humans)[0]
f_resu = resultant_force(robot, humans)[0]
print("F_attr          ", np.round(f_attr, 3))
for i, f in enumerate(f_rep):
    print(f"F_repu of human {i + 1}", np.round(f, 3))
print("F_resu (eq. 16) ", np.round(f_resu, 3), f"direction {np.degrees(np.arctan2(f_resu[1], f_resu[0])):.1f} deg")
print(f"sum check: {np.allclose(f_attr + f_rep.sum(0), f_resu)}; contact clamp {CONTACT_EPS} m")

# %% [markdown]
# ## The field around the crowd
# Place the robot at every point of a grid (same goal) and draw the direction of
# $\mathbf F_{resu}$ there, coloured by $\log_{10}$ of its magnitude: far from everyone the arrows
# point at the goal (star); inside a dotted influence disc they bend away from that pedestrian; right
# next to someone the push explodes as $1/d_i^3$. The red arrow is the expected direction at the
# robot. On the right, the direction reward of each of the 16 headings of the action set.

# %%
fig, drawn = apf_view(robot[0], humans[0])
display(fig)

# %% [markdown]
# ## The direction reward
# With $\theta_{resu}^t$ the direction of $\mathbf F_{resu}^t$ and $\theta_0^t$ the direction the
# robot actually moved, eq. 17 reads
#
# $$r_{dire}^t = -\zeta\,\frac{|\theta_{resu}^t-\theta_0^t|}{\pi},$$
#
# with the angle difference wrapped to $[0, \pi]$, so $r_{dire}\in[-\zeta, 0]$: 0 when moving exactly
# along the force, $-\zeta$ when moving against it. Dividing by $\pi$ keeps it on the scale of the
# position reward (notebook 03). The remaining choices of the module:
# * **Which state**: the force is evaluated *before* the step (the robot chooses given where the crowd
#   is), $\theta_0$ is the direction of the executed velocity `next_robot[:, 2:4]`.
# * **Standing still**: with zero velocity $\theta_0$ falls back on the heading $\theta$. A free pass
#   (reward 0) for stopping was rejected: it would bias the robot towards freezing in crowds.
# * **No preferred direction**: if $\mathbf F_{resu} = 0$ (on the goal, nobody near) the reward is 0.

# %%
# NBVAL_CHECK_OUTPUT
headings, rewards = heading_rewards(RewardConfig(), robot[0], humans[0])
for h, r in zip(np.degrees(headings), rewards, strict=True):
    print(f"heading {h:5.1f} deg  r_dire = {r:+.4f}")
print(f"best heading {np.degrees(headings[rewards.argmax()]):.1f} deg, "
      f"expected direction {np.degrees(drawn['theta_resu']):.1f} deg")

# %% [markdown]
# Stopping is judged by the heading the robot keeps, and a robot on its goal with nobody in range
# has no preferred direction at all:

# %%
# NBVAL_CHECK_OUTPUT
stopped = robot.copy()
stopped[:, 2:4] = 0.0  # zero velocity; heading theta stays
print("theta_0 when stopped (deg):", np.round(np.degrees(motion_direction(stopped)), 1),
      "= heading", np.round(np.degrees(robot[:, 8]), 1))
print("r_dire when stopped:", np.round(direction_reward(RewardConfig(), robot, humans, stopped), 4))
on_goal = robot.copy()
on_goal[:, :2] = on_goal[:, 5:7]
far = humans.copy()
far[..., :2] += 50.0  # everyone out of range
print("r_dire on the goal, nobody near:", direction_reward(RewardConfig(), on_goal, far, on_goal))

# %% [markdown]
# ## Two readings of $d_i$ and $d_{huma}$
# The paper writes the same symbol $d_i^t$ in eq. 13/15 (the field) and in eq. 20/22 (collision
# when $d_i \le 0$, discomfort when $d_i \le d_{safe}$). Eq. 20/22 only make sense for the distance
# between the two *surfaces*, $|p_0 - p_i| - r_0 - r_i$, so one reading (`apf_distance="surface"`)
# uses it in the field too; $d_{huma} = 3$ m is then 3.6 m between centres. But the angular pedestrian
# grid (eq. 5-6, notebook 04) reads the same $d_{huma}$ as a distance between *centres*, and so can
# the field (`apf_distance="centre"`). The choice is not cosmetic: at a surface distance of 0.4 m the
# push is $(1/0.4 - 1/3)/0.4^2 \approx 13.5$ instead of $(1/1 - 1/3)/1^2 \approx 0.67$ between
# centres, and it reaches 0.6 m further. `goal_alignment` gives the cosine between $\mathbf F_{resu}$
# and the goal direction; below zero the direction reward pays the robot for moving *away* from its
# goal. On 20 validation crowds driven by the ORCA robot:

# %%
# NBVAL_CHECK_OUTPUT
from mibe_lab.evaluate import run_episodes
from mibe_lab.inductive_bias.apf import goal_alignment

records = run_episodes(make_policy("orca", config), config, 20, phase="val", record=True)
for reading in ("surface", "centre"):
    cfg = RewardConfig(apf_distance=reading)
    cosine = np.concatenate([goal_alignment(cfg, r[:-1], h[:-1])
                             for r, h in zip(records.robot_path, records.human_path, strict=True)])
    print(f"{reading:8s}: the force points away from the goal on {(cosine < 0).mean():.1%} of "
          f"{len(cosine)} steps")

# %% [markdown]
# Under the surface reading the APF turns away from the goal on more than a quarter of the steps,
# so eq. 17 keeps pushing the robot sideways and back: safe, but slow. Which reading trains the better
# navigator is an empirical question; `mibe_lab.train.recipe_study` answers it on validation crowds
# (notebook 09), and the package default follows that answer. Both readings stay a config switch.

# %% [markdown]
# ## What the field teaches, and a field that bends
# With the paper's constants the goal's pull $\delta d_g$ is about the route's length (8 at the
# start), while a person 1 m away pushes with $\phi(1/d_i - 1/d_{huma})/d_i^2 \approx 0.67$, so
# $\mathbf F_{resu}$ points almost at the goal. Eq. 17 then charges a 45° sidestep around someone
# $\zeta/4 = 0.025$ per step, whatever the speed, and creeping along the field nothing. Beyond the
# paper, a unit-size pull (`RewardConfig(attraction="unit")`, the conic APF) lets the crowd bend it.
# How far the field turns from the goal over the first 3 s of the same ORCA routes:

# %%
# NBVAL_CHECK_OUTPUT
for attraction in ("linear", "unit"):
    cfg = RewardConfig(attraction=attraction)
    off = np.degrees(np.arccos(np.clip(np.concatenate(
        [goal_alignment(cfg, r[:12], h[:12]) for r, h in zip(records.robot_path, records.human_path, strict=True)]),
        -1, 1)))
    print(f"{attraction:6s} pull: the field is {off.mean():4.1f} deg off the goal on average, "
          f"more than 45 deg on {(off > 45).mean():.1%} of {len(off)} steps")

# %% [markdown]
# Lesson 12 shows what each field teaches a trained robot, and which variant of eq. 17 a study on
# validation crowds chose.

# %% [markdown]
# ## Explore
# Move the robot and change $\delta$, $\phi$, $d_{huma}$, $\zeta$. Try $\phi = 0$ (pure goal
# seeking), a large $\phi$ with a small $d_{huma}$ (short-range but sharp repulsion), and the robot
# placed right between two pedestrians. (The sliders need a live kernel: until the cell has run, a line of text such as `VBox(children=(HBox(...` stands where the sliders will be.)

# %%
apf_explorer(robot[0], humans[0])

# %% [markdown]
# ## Summary
# * The APF turns the goal and the crowd into one force $\mathbf F_{resu}$ (eq. 12-16); its direction
#   is the model's expected motion direction.
# * The direction reward (eq. 17) charges $\zeta$ times the normalised angle between that direction
#   and the executed one: $r_{dire}\in[-\zeta, 0]$, best for the heading along the force.
# * $d_i$ and $d_{huma}$ are read surface to surface or centre to centre (`RewardConfig.apf_distance`);
#   the surface reading turns the force away from the goal far more often. Contact is clamped, the
#   force is evaluated before the step and a stopped robot is judged by its heading.

# %% [markdown]
# ## Exercises
# 1. **Eq. 15 by hand.** Write `repulsive_force(p_robot, p_human, radius_sum, phi, d_huma)`: the push of
#    one human on the robot, with $d_i$ the surface distance $|p_0 - p_i| - (r_0 + r_i)$.
#    `check_repulsive_force` compares it with `apf.repulsive_force`.
# 2. With $\phi = 0$ the crowd is ignored. Show that the best heading is then the one closest to the
#    goal direction.
# 3. Why is $r_{dire}$ never below $-\zeta$? Check it on every heading for $\zeta = 0.3$.

# %%
from mibe_lab.exercises import check_repulsive_force, solutions


def repulsive_force_of(p_robot, p_human, radius_sum, phi, d_huma):
    raise NotImplementedError  # your code here


passed = check_repulsive_force(repulsive_force_of)

# %% [markdown]
# ### Solution
# A worked answer is `mibe_lab.exercises.solutions.repulsive_force`; the hidden cell below checks it with the same checker (expand it once you have tried).

# %% jupyter={"source_hidden": true}
# NBVAL_CHECK_OUTPUT
assert check_repulsive_force(solutions.repulsive_force)
# 2. no repulsion: the best heading points at the goal
_, goal_only = heading_rewards(RewardConfig(phi=0.0), robot[0], humans[0])
goal_angle = np.arctan2(*(robot[0, 5:7] - robot[0, :2])[::-1])
gaps = np.abs(np.angle(np.exp(1j * (headings - goal_angle))))
assert goal_only.argmax() == gaps.argmin()
# 1. eq. 15 by hand for the closest human, against the library
i = int(surface_distance(robot, humans)[0].argmin())
offset = robot[0, :2] - humans[0, i, :2]
d = np.linalg.norm(offset) - robot[0, 4] - humans[0, i, 4]
by_hand = 1.0 * (1 / d - 1 / 3.0) / d**2 * offset / np.linalg.norm(offset)
assert np.allclose(by_hand, repulsive_force(robot, humans)[0, i])
# 3. the range of eq. 17
_, r = heading_rewards(RewardConfig(zeta=0.3), robot[0], humans[0])
assert (r >= -0.3).all() and (r <= 0).all()
print("all checks passed")
