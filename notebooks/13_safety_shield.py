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
# # 13 · A safety shield: the paper's limitation, measured
#
# **What you will learn:** a safety shield for any policy: swept-disc tests over a short horizon, why one step is not enough, and what it costs. **Needs:** lesson 11. **Time:** about 40 minutes.
#
# The paper closes by conceding that its robot "still has a probability of collision". Every learned
# method here collides too, some of the time. A **shield** is the oldest answer from safe control: let
# the policy decide, then veto its decision when a simple model of the world says it is about to hurt
# someone, and take the policy's next best choice instead. `mibe_lab.policies.shield.Shielded` wraps any
# policy (ORCA, the value-lookahead methods, the Q + tree-search methods), needs no training, and is
# batched like every policy here.
#
# This notebook: the collision rates to beat; the idea (reachable sets, a swept disc, two tests, why
# one step of foresight is not enough, and what no shield can promise when humans cannot see the
# robot); the shield on the crowd of Fig. 7 and on a crowd where a one-step shield fails; a widget over
# its horizon, margin and fallback; why collisions remain, and each scene's setting chosen on
# validation crowds against them; what it does on the test crowds for every shipped seed; what it
# costs per decision.

# %%
# %matplotlib inline
import time

import ipywidgets as widgets
import matplotlib.pyplot as plt
import numpy as np
import torch
from IPython.display import Markdown, display

from mibe_lab import settings
from mibe_lab.config import SHIELD_FALLBACKS, ShieldConfig, scenario_config, shield_config
from mibe_lab.evaluate import run_case
from mibe_lab.exercises import check_shield_choice, check_swept_clearance, solutions
from mibe_lab.naming import checkpoint_path
from mibe_lab.policies import make_policy
from mibe_lab.policies.shield import Shielded, choose, predict_humans, sweep_clearance
from mibe_lab.results.files import read_table
from mibe_lab.results.reproduce import FIGURE_CASE
from mibe_lab.results.shield_diagnosis import diagnosis_markdown
from mibe_lab.results.shield_sweep import sweep_markdown
from mibe_lab.results.shield_targets import targets_markdown, transfer_line
from mibe_lab.sim.actions import action_table
from mibe_lab.viz.explorer import draw_scene, slider_explorer
from mibe_lab.viz.notebook import compact_figures
from mibe_lab.viz.trajectories import episode_case, plot_comparison

compact_figures()  # small inline PNGs: an 80-dpi, 256-colour palette

torch.set_num_threads(1)  # small networks: one thread is fastest
GENERAL, DENSE = scenario_config("general_dense"), scenario_config("dense")
print("fast mode:", settings.FAST)
print("default shield:", ShieldConfig().label)
for scene in ("general_dense", "dense"):
    print(f"{scene} shield: {shield_config(scene).label}")

# %% [markdown]
# ## The collisions to remove
# The shipped Tables 1 and 2 (500 test crowds each): collision rate with its 95% Wilson interval.

# %%
# NBVAL_CHECK_OUTPUT
for scene, stem in (("general_dense", "table1_general_dense"), ("dense", "table2_dense")):
    table = read_table(stem)
    cells = [f"{m} {100 * r['collision_rate']:.1f}% [{100 * r['collision_rate_ci'][0]:.1f}, "
             f"{100 * r['collision_rate_ci'][1]:.1f}]" for m, r in table.items()]
    print(f"{scene}:\n  " + "\n  ".join(cells))

# %% [markdown]
# ## The idea
#
# **Reachable sets.** In time $t$ the holonomic robot can be anywhere in the disc of radius
# $v_{pref}\,t$ around it (it sets its velocity directly). A human walking at up to $v_{max} = 1$ m/s
# can be anywhere in a disc of radius $v_{max}\,t$ around its position, and the robot touches it if
# their centres come within $r_0 + r_i$. A *guarantee* against every possible human motion would
# need a point of the robot's disc outside the union of the humans' grown discs, at every future
# time. Humans here are as fast as the robot, so these worst-case sets swallow the robot's within a
# second or two in a crowd (computed below). A shield therefore does not bound what humans *could*
# do; it checks the robot's options against a **prediction** of what they *will* do, and that
# prediction can be wrong.
#
# **The swept disc.** Over a horizon $T = H\,\Delta t$ the robot holds a candidate velocity $v_k$
# while human $i$ walks at its current velocity $u_i$ (or along a learned state predictor's roll-out,
# segment by segment). The clearance of candidate $k$ to human $i$ is the smallest surface distance
# over the sweep,
#
# $$c_{ki} = \min_{t\in[0,T]}\big\lVert (p_i - p_0) + (u_i - v_k)\,t \big\rVert - (r_0 + r_i),$$
#
# the same closest approach of two straight motions by which the simulator detects a collision
# inside a step (`mibe_lab.sim.events`). With $e = (u_i - v_k)T$ and $d = p_i - p_0$ the minimiser is
# $s^* = \mathrm{clip}(-d\cdot e/|e|^2, 0, 1)$ of $\lVert d + s\,e\rVert$.
#
# **Two tests, then the least bad.** The candidates are the policy's own velocity ($k = 0$) and its
# 81 actions, ranked by the policy: value methods by their one-step lookahead
# $r + \bar\gamma V(s')$, Q methods by the planner's $Q$, ORCA by nearness to its velocity. Candidate
# $k$ passes at distance $m$ if $c_{ki} \ge \min(m, c_i(0))$ for every human, where $c_i(0)$ is the gap
# now: a robot already closer than $m$ may hold or widen the gap, never close it. The shield takes the
# best-ranked candidate that passes $m = d_{safe} + \text{margin}$ (discomfort, $d_{safe} = 0.2$ m),
# else the best-ranked passing $m = \text{margin}$ (contact), else the candidate with the largest
# $\min_i c_{ki}$. When the policy's own velocity passes the first test it goes out unchanged.
#
# **Why one step is not enough.** A one-step check ($H = 1$, 0.25 s) asks whether the next step
# touches someone. But a human heading for the robot's path closes $0.25$ m per step and the robot is
# no faster: to get out of the way of a 0.6 m wide pair of discs it needs to start about
# $(r_0 + r_i + d_{safe})/v \approx 0.8$ s early, about 3 steps. One step of foresight lets the robot
# walk into places from which, a step later, no velocity keeps it clear of two converging humans.
#
# **What it cannot guarantee.** Humans cannot see the robot and do not make room; they turn when ORCA
# steers them around each other and when they take a new goal. The prediction is a guess, so the
# shield lowers the probability of a collision and cannot make it zero; and where every candidate
# fails both tests it can only take the widest gap.
#
# The clearance by hand: the robot at the origin, a human 2 m ahead standing still, another crossing
# from the right; five candidate velocities, swept for one step and for four.

# %%
# NBVAL_CHECK_OUTPUT
robot = np.array([[0.0, 0.0, 0.0, 0.0, 0.3, 0.0, 4.0, 1.0, np.pi / 2]])
humans = np.array([[[0.0, 2.0, 0.0, 0.0, 0.3], [1.5, 1.0, -1.0, 0.0, 0.3]]])
candidates = {"up 1 m/s": (0.0, 1.0), "up 0.5 m/s": (0.0, 0.5), "stop": (0.0, 0.0),
              "left 1 m/s": (-1.0, 0.0), "down 1 m/s": (0.0, -1.0)}
velocities = np.array([list(candidates.values())])
print(f"{'candidate':>12s} | {'H = 1: c_k1, c_k2':>18s} | {'H = 4: c_k1, c_k2':>18s}")
rows = {}
for steps in (1, 4):
    knots = predict_humans(humans, steps, GENERAL.time_step)
    rows[steps] = sweep_clearance(robot, velocities, knots, humans[..., 4], steps * GENERAL.time_step)[0]
for k, name in enumerate(candidates):
    one, four = np.round(rows[1][k], 3), np.round(rows[4][k], 3)
    print(f"{name:>12s} | {one[0]:8.3f} {one[1]:8.3f}  | {four[0]:8.3f} {four[1]:8.3f}")

# %% [markdown]
# Over one step every candidate keeps more than 0.2 m from both humans. Over a second, walking up at
# full speed meets the crossing human (negative: the discs overlap) and half speed comes within
# 0.11 m of it; stopping (the human crosses in front), moving left or moving back keep clear.
#
# The choice rule on the same numbers, with the policy preferring them in the order listed (the
# first is "its own"):

# %%
# NBVAL_CHECK_OUTPUT
current = np.sqrt(((humans[0, :, :2] - robot[0, :2]) ** 2).sum(-1)) - 0.6
ranking = np.array([[np.inf, 4.0, 3.0, 2.0, 1.0]])
for steps in (1, 4):
    choice, tier = choose(rows[steps][None], current[None], ranking, (0.2, 0.0))
    print(f"H = {steps}: takes '{list(candidates)[choice[0]]}' (test {tier[0]}: "
          f"{('discomfort', 'contact', 'fallback')[tier[0] - 1]})")

# %% [markdown]
# ### Worst-case reachable sets in a real crowd
# A dense validation crowd (case 111, where the shield was designed, with checkpoints since retired;
# the cell prints how the shipped MIBE-DRL ends there), at its last decision that a one-step check
# accepts and a four-step check rejects: what fraction of the robot's reachable disc
# lies outside every human's worst-case disc (radius $r_0 + r_i + v_{max} t$) as $t$ grows? Sampled on
# a grid.

# %%
mibe_dense = make_policy("mibe", DENSE, checkpoint=checkpoint_path("dense", "mibe"))
CASE = 111  # the validation crowd the shield was designed on (the cells print what happens there now)
plain_case = run_case(mibe_dense, DENSE, CASE, phase="val")
path_r, path_h = plain_case.robot_path[0], plain_case.human_path[0]


def passes_first_test(robot, humans, velocity, steps):
    """Does holding ``velocity`` (2,) for ``steps`` keep d_safe from the predicted humans?"""
    knots = predict_humans(humans[None], steps, DENSE.time_step)
    c = sweep_clearance(robot[None], velocity[None, None], knots, humans[None, :, 4], steps * DENSE.time_step)
    now = np.sqrt(((humans[:, :2] - robot[:2]) ** 2).sum(-1)) - humans[:, 4] - robot[4]
    return bool((c[0, 0] >= np.minimum(DENSE.d_safe, now) - 1e-9).all())


# the last decision before the collision that a one-step check accepts and a four-step one does not
k = max(j for j in range(plain_case.steps[0]) if passes_first_test(path_r[j], path_h[j], path_r[j + 1, 2:4], 1)
        and not passes_first_test(path_r[j], path_h[j], path_r[j + 1, 2:4], 4))
robot_k, humans_k, taken = path_r[k], path_h[k], path_r[k + 1, 2:4]
print(f"plain MIBE-DRL: {plain_case.outcome[0]} at {plain_case.time[0]:.2f} s; the state at {k * 0.25:.2f} s:")
grid = np.stack(np.meshgrid(np.linspace(-1, 1, 201), np.linspace(-1, 1, 201)), -1).reshape(-1, 2)
grid = grid[(grid**2).sum(-1) <= 1]
for t in (0.25, 0.5, 1.0, 2.0):
    points = robot_k[:2] + grid * robot_k[7] * t  # the robot's reachable disc
    gap = np.sqrt(((points[:, None] - humans_k[None, :, :2]) ** 2).sum(-1)) - humans_k[:, 4] - robot_k[4]
    free = (gap > 1.0 * t).all(-1).mean()
    print(f"t = {t:4.2f} s: {100 * free:5.1f}% of the reachable disc is outside every human's worst case")

# %% [markdown]
# ### One decision as a map of the 81 actions
# The same state. Each dot is an action's velocity (the 5 speeds x 16 headings, stop in the middle),
# coloured by the tests with a one-step sweep (middle) and a four-step sweep (right): green keeps
# $d_{safe}$, orange avoids contact only, red touches a predicted human. The cross is the velocity
# MIBE-DRL took. One step accepts it; four steps see where it leads.

# %%
table = action_table(1.0)
actions = np.stack([table[:, 0] * np.cos(table[:, 1]), table[:, 0] * np.sin(table[:, 1])], -1)
now = np.sqrt(((humans_k[:, :2] - robot_k[:2]) ** 2).sum(-1)) - humans_k[:, 4] - robot_k[4]
fig, axes = plt.subplots(1, 3, figsize=(10.8, 3.6), layout="constrained")
draw_scene(axes[0], robot_k, humans_k)
axes[0].arrow(*robot_k[:2], *taken, width=0.04, color="k")
axes[0].set_title(f"dense validation case {CASE} at {k * 0.25:.2f} s")
for ax, steps in zip(axes[1:], (1, 4), strict=True):
    c = sweep_clearance(robot_k[None], np.concatenate([actions, taken[None]])[None],
                        predict_humans(humans_k[None], steps, DENSE.time_step), humans_k[None, :, 4],
                        steps * DENSE.time_step)[0]
    comfort = (c >= np.minimum(0.2, now) - 1e-9).all(-1)
    contact = (c >= np.minimum(0.0, now) - 1e-9).all(-1)
    colour = np.where(comfort, "tab:green", np.where(contact, "tab:orange", "tab:red"))
    ax.scatter(actions[:, 0], actions[:, 1], c=colour[:-1], s=40)
    ax.plot(*taken, "kx", ms=12, mew=2)
    ax.set(aspect="equal", xlabel="vx (m/s)", ylabel="vy (m/s)",
           title=f"H = {steps} ({steps * DENSE.time_step:g} s): the taken velocity "
                 f"{'passes' if comfort[-1] else 'fails'}")
plt.show()

# %% [markdown]
# ## The shield on Fig. 7's test case
# Test case 0 of the general dense scene (the crowd of Fig. 7): ORCA, which trusts the invisible
# humans to share the avoidance, and MIBE-DRL, each without and with the scene's shield
# (`shield_config("general_dense")`).

# %%
mibe_general = make_policy("mibe", GENERAL, checkpoint=checkpoint_path("general_dense", "mibe"))
SHIELD = shield_config("general_dense")
robots = {"ORCA": make_policy("orca", GENERAL),
          "ORCA + shield": Shielded(make_policy("orca", GENERAL), GENERAL, SHIELD),
          "MIBE": mibe_general, "MIBE + shield": Shielded(mibe_general, GENERAL, SHIELD)}
cases = {}
for name, policy in robots.items():
    records = run_case(policy, GENERAL, FIGURE_CASE)
    note = f", {policy.stats()['overrides']} of {policy.stats()['decisions']} overridden" \
        if isinstance(policy, Shielded) else ""
    print(f"{name:14s} {records.outcome[0]:9s} {records.time[0]:5.2f} s, closest "
          f"{records.min_separation[0]:6.3f} m{note}")
    cases[f"{name} ({records.outcome[0]})"] = episode_case(records, 0)
fig = plot_comparison(cases, ncols=4, dt=GENERAL.time_step, panel_size=2.9)
plt.show()

# %% [markdown]
# ## Where one step of foresight fails
# Dense validation case 111 again, driven by MIBE-DRL alone, behind a one-step shield and behind the
# default four-step shield. Each line prints how the episode ends and how often the shield stepped in
# (`stats`: the contact test and the fallback, the widest gap, are the decisions where no candidate
# kept $d_{safe}$): a one-step shield can accept an approach that leaves no way out a second later.

# %%
cases = {f"MIBE ({plain_case.outcome[0]})": episode_case(plain_case, 0)}
for steps in (1, 4):
    shielded = Shielded(mibe_dense, DENSE, ShieldConfig(horizon_steps=steps))
    records = run_case(shielded, DENSE, CASE, phase="val")
    s = shielded.stats()
    print(f"H = {steps}: {records.outcome[0]} at {records.time[0]:.2f} s; {s['overrides']} of "
          f"{s['decisions']} decisions overridden (contact test {s['contact']}, fallback {s['fallback']})")
    cases[f"shield H={steps} ({records.outcome[0]})"] = episode_case(records, 0)
fig = plot_comparison(cases, ncols=3, dt=DENSE.time_step, panel_size=3.6)
plt.show()


# %% [markdown]
# ## Explore: horizon, margin and fallback
# `shield_view` drives the dense validation case 111 with MIBE-DRL behind a shield of the given
# horizon (steps of 0.25 s), margin (m) and fallback (what it takes where no candidate passes even
# the contact test: the `widest` gap of the horizon, or the `latest` predicted contact), and draws
# it; the controls re-run it. They need a live kernel: until the cell has run, a line of text such
# as `VBox(children=(HBox(...` stands where they will be.

# %%
def shield_view(horizon_steps=4, margin=0.0, fallback="widest"):
    """The shielded MIBE-DRL on the dense validation case; returns the figure and its numbers."""
    setting = ShieldConfig(horizon_steps=horizon_steps, margin=margin, fallback=fallback)
    shielded = Shielded(mibe_dense, DENSE, setting)
    records = run_case(shielded, DENSE, CASE, phase="val")
    numbers = {"outcome": str(records.outcome[0]), "time": float(records.time[0]),
               "closest_m": round(float(records.min_separation[0]), 3), **shielded.stats()}
    fig = plot_comparison({f"H={horizon_steps}, margin={margin:g}, {fallback} ({numbers['outcome']})":
                           episode_case(records, 0)}, dt=DENSE.time_step, panel_size=4.5)
    plt.close(fig)
    return fig, numbers


controls = {"horizon_steps": widgets.IntSlider(value=4, min=1, max=12, description="H (steps)",
                                               continuous_update=False),
            "margin": widgets.FloatSlider(value=0.0, min=0.0, max=0.3, step=0.05, description="margin (m)",
                                          continuous_update=False),
            "fallback": widgets.Dropdown(options=SHIELD_FALLBACKS, value="widest", description="fallback")}
slider_explorer(shield_view, controls)

# %% [markdown]
# ## What is left under the shield, and why
# `mibe_lab.results.shield_diagnosis` replays every collision left under a shield on validation
# crowds (the shipped seed-0 checkpoints; no test crowd) and names its cause, the first of:
# * *no safe candidate*: at some step of the horizon before it, no candidate passed even the contact
#   test, so the fallback had to take one that touches;
# * *re-sampled goal*: the human hit turned to a new goal within the horizon, which a
#   constant-velocity prediction cannot know;
# * *prediction error*: the chosen action was predicted clear, and the humans did otherwise (ORCA
#   turns and slows them).
#
# The stored breakdowns (`data/results/shield_diagnosis.csv`), with the default shield and with each
# scene's chosen setting:

# %%
display(Markdown(diagnosis_markdown()))

# %% [markdown]
# Read the default's rows first: where most collisions come with *no safe candidate*, the crowd
# closed in faster than a one-second look-ahead could open a gap, and a better prediction would not
# have helped. The tables with `learned` in their setting swap constant velocity for a learned crowd
# model (`shield_diagnosis.crowd_model`: a Q method's own state predictor, MIBE-DRL's for the value
# methods). A real robot could have one too: it needs only the humans' observed positions and
# velocities, which every policy here already gets. It can remove only the *prediction error* and
# *re-sampled goal* rows. Two remedies follow from it: **act earlier** (a longer horizon, so that the discomfort
# test steers away before the trap closes) and **a fallback that keeps the gap open longest**
# (`latest`: the candidate whose predicted contact comes latest, instead of the widest gap at one
# instant).
#
# ## Each scene's setting, chosen on validation crowds
# `mibe_lab.results.shield_sweep` runs both remedies on the six learned methods' seed-0 checkpoints,
# on validation crowds of each scene, and applies a rule written in code before any result existed
# (printed with the tables): a setting must keep every method's success, timeouts and time within
# the targets against unshielded, and the fewest pooled collisions win. The chosen settings are
# `mibe_lab.config.SHIELD_SETTINGS`, and `shield_config(scene)` gives them.

# %%
display(Markdown(sweep_markdown()))

# %% [markdown]
# ## On the test crowds, every shipped seed
# Only now the test crowds: `mibe_lab.results.shield_targets` runs every shipped seed of every
# learned method behind its scene's setting on the test crowds of Tables 1 and 2 and sets each
# against the same checkpoint unshielded, pooled over the seeds.

# %%
display(Markdown(targets_markdown()))

# %% [markdown]
# ## Beyond the training crowd
# Where humans stop at their goals (`crowdnav_classic`), the general dense robots carry their own
# scene's shield (seed 0, `data/results/table_shield_crowdnav_classic.md`). A shield that only adds
# caution can freeze a robot among humans who stand still, so read the timeouts beside the collisions.

# %%
print(transfer_line("crowdnav_classic"))

# %% [markdown]
# ## Cost per decision
# The shield's own time per decision at batch 1 (`stats()["ms_per_call"]` counts only the shield,
# not the wrapped policy), over the steps of a few validation crowds, against the policy's own
# decision time, behind each scene's setting. (Machine-dependent; nbval does not check it;
# `benchmarks/bench_shield.py` times every method.)

# %%
repeats = settings.fast_or(5, 1)
for scene, config in (("general_dense", GENERAL), ("dense", DENSE)):
    for method in ("sg_dqn", "mibe"):
        policy = make_policy(method, config, checkpoint=checkpoint_path(scene, method))
        shielded = Shielded(policy, config, shield_config(scene))
        start, steps = time.perf_counter(), 0
        for case in range(repeats):
            steps += int(run_case(shielded, config, case, phase="val", record=False).steps[0])
        total_ms = 1e3 * (time.perf_counter() - start) / steps
        s = shielded.stats()
        print(f"{scene:13s} {method:7s} shield {s['ms_per_call']:.3f} ms of {total_ms:.2f} ms per decision "
              f"({100 * s['override_fraction']:.1f}% overridden)")


# %% [markdown]
# ## Summary
# * The shield sweeps the robot disc along each candidate velocity for $H$ steps against predicted
#   humans and takes the policy's best-ranked candidate that keeps $d_{safe}$ (else contact, else the
#   fallback: the widest gap, or the latest contact). It needs no training and wraps every policy here.
# * Most collisions left behind the default shield come where no candidate is safe any more; each
#   scene's setting was chosen against that on validation crowds by a rule fixed in code before the
#   sweep, and only then run on the test crowds, for every shipped seed.
# * The tables marked `learned` show what a better crowd model changes; it is not a scene's
#   setting, which the sweep chose with constant velocity.
# * One step of foresight is not enough: a human who walks at the robot's speed must be dodged about
#   three steps ahead.
# * Nothing is guaranteed: the humans cannot see the robot and the constant-velocity prediction is a
#   guess; worst-case reachable sets cover most of the robot's options within a second in a crowd.
#
# ## Exercises
# 1. **The swept clearance.** Write `swept_clearance(p_robot, v_robot, p_human, v_human, radius_sum,
#    horizon)` for one robot and one human, each moving at constant velocity for `horizon` s: the
#    minimum over $t \in [0, T]$ of the surface distance (closed form, no sampling).
# 2. **The choice rule.** Write `shield_choice(clearance, current, ranking, distances)` for one scene:
#    `clearance` $(K, N)$, `current` $(N,)$ gaps now, `ranking` $(K,)$ (larger is better), `distances`
#    the tests in order; return the index the shield takes.
# 3. **(Open)** Time `ShieldConfig(prediction="learned")` against constant velocity per decision
#    (the cell above): what does the better crowd model cost, and where would you spend it?
#
# Each checker says what is wrong.

# %%
def swept_clearance(p_robot, v_robot, p_human, v_human, radius_sum, horizon):
    raise NotImplementedError


def shield_choice(clearance, current, ranking, distances):
    raise NotImplementedError


verdicts = [check_swept_clearance(swept_clearance), check_shield_choice(shield_choice)]


# %% [markdown]
# ### Solutions
# Worked answers are `mibe_lab.exercises.solutions.swept_clearance` and `shield_choice`; the hidden
# cell below checks them with the same checkers (expand it once you have tried).

# %% jupyter={"source_hidden": true}
# NBVAL_CHECK_OUTPUT
assert check_swept_clearance(solutions.swept_clearance)
assert check_shield_choice(solutions.shield_choice)
