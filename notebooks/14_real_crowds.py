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
# # 14 · Real crowds: the policies among recorded pedestrians
#
# **What you will learn:** what the ETH and UCY recordings are; how a replayed episode is drawn from
# them; why replayed people cannot react, and what that makes a collision mean; what a policy trained
# on 5 or 10 simulated humans sees among dozens of real ones; how every shipped policy fares there.
# **Needs:** lessons 01 (ORCA humans) and 11 (the metrics and their intervals). **Time:** about 25 minutes.
#
# Every other number in this course comes from one synthetic crowd: ORCA humans who cannot see the
# robot, crossing a circle or a square. The paper names this as its third limitation ("the
# experimental scenarios in this study are relatively structured"). Here the crowd is real: the
# pedestrians of five standard recordings, replayed around the robot on the simulator's 0.25 s grid.
# The environment, the policies, the tree search and the shield are the same: only the humans change
# (`mibe_lab.sim.real_crowd.RealCrowdSim`, behind `mibe-lab evaluate --scenario eth`).

# %%
# %matplotlib inline
import matplotlib.pyplot as plt
import numpy as np
import torch
from IPython.display import Markdown, display

from mibe_lab import settings
from mibe_lab.config import REAL_SCENES, scenario_config
from mibe_lab.evaluate import compute_metrics, run_episodes
from mibe_lab.exercises import check_nearest_in_range, solutions
from mibe_lab.policies.base import Standing
from mibe_lab.results import real_claims, real_crowds, real_reading
from mibe_lab.sim import recordings, replay
from mibe_lab.viz.notebook import compact_figures
from mibe_lab.viz.real_crowd_plot import plot_tracks, real_crowd_explorer

compact_figures()  # small inline PNGs: an 80-dpi, 256-colour palette
torch.set_num_threads(1)
print("fast mode:", settings.FAST)

# %% [markdown]
# ## The recordings
# Five scenes of the standard leave-one-out protocol: `eth` and `hotel` (ETH, filmed from above a
# university entrance and a hotel's pavement), `univ` (two UCY recordings of a university square,
# one after the other), `zara1` and `zara2` (UCY, a shop front). Each file lists, per annotated frame,
# every pedestrian's position in metres; `recordings` reads them with each file's own time base and
# resamples every track linearly to the simulator's step (a gap over 1.2 s splits a track in two).
# The README in `data/real_crowds/eth_ucy/` gives their provenance and pitfalls.

# %%
# NBVAL_CHECK_OUTPUT
for scene in REAL_SCENES:
    line = replay.timeline(scene)
    present = np.isfinite(line.positions[..., 0]).sum(1)
    speed = np.median(recordings.walking_speeds(recordings.scene_tracks(scene)))
    print(
        f"{scene:6s} {line.positions.shape[1]:4d} track pieces, {line.steps * line.dt / 60:5.1f} min, "
        f"{present[present > 0].mean():4.1f} on the scene on average (most {present.max()}), "
        f"median walking speed {speed:.2f} m/s, {len(replay.start_steps(line))} start steps"
    )

# %% [markdown]
# ## An episode among them
# An episode is fixed by its seed (`replay.sample_episode`): a start step with at least
# `MIN_PEOPLE` pedestrians inside the scene's **focus region** (dashed: the box between the 10th and
# 90th percentiles of every annotated position, where the scene is densely annotated), a robot start
# drawn in that region and a goal `ROUTE_LENGTH` away in it (the simulator's 8 m route), redrawn while
# the start is within `START_CLEARANCE` of a pedestrian. The limits below are printed from the code.

# %%
# NBVAL_CHECK_OUTPUT
print(
    f"MIN_PEOPLE {replay.MIN_PEOPLE}, ROUTE_LENGTH {replay.ROUTE_LENGTH} m, START_CLEARANCE "
    f"{replay.START_CLEARANCE} m, TIME_LIMIT {replay.TIME_LIMIT} s, GRACE_STEPS {replay.GRACE_STEPS} "
    f"({replay.GRACE_STEPS * 0.25:.2f} s), SENSING_RANGE {replay.SENSING_RANGE} m"
)
episode = replay.sample_episode(replay.timeline("zara1"), 2_000_000)
print(f"zara1, test episode 0: start step {episode.start_step}, robot {episode.robot_start.round(2)} -> goal "
      f"{episode.robot_goal.round(2)}")
fig = plot_tracks("zara1", episode.start_step)
fig.axes[0].plot(*np.stack([episode.robot_start, episode.robot_goal]).T, "k-*", ms=10)
plt.show()

# %% [markdown]
# The time limit is the simulator's 25 s for the same route: about three times the straight-line
# time, so a robot that waits for a gap has time to, and one that freezes times out. People who
# **appear next to the robot** (a track that starts mid-scene, at an entrance or out of an occlusion)
# cannot be avoided at their first step: for `GRACE_STEPS` steps after a track starts, contact with
# it counts as neither a collision nor discomfort.
#
# ## Replayed people cannot react
# In `replay` mode the pedestrians walk exactly as recorded, whatever the robot does. So a
# collision is the robot's fault by construction, and a robot that stands still is hit. In `orca`
# mode the humans are ORCA agents seeded from the recording (each track's first and last positions
# as start and goal, at its own mean speed); they may see the robot or not. A standing robot on the
# same test episodes:

# %%
# NBVAL_CHECK_OUTPUT
count = 50  # a standing robot costs nothing: the same count in fast mode
for mode, visible in (("replay", False), ("orca", False), ("orca", True)):
    config = scenario_config("zara2", human_mode=mode, robot_visible=visible)
    m = compute_metrics(run_episodes(Standing(), config, count, batch_size=count))
    lo, hi = m["collision_rate_ci"]
    seen = "see the robot" if visible else "cannot see it"
    print(f"zara2, {mode:6s} humans who {seen}: a standing robot is hit in {m['collision_rate']:.2f} "
          f"[{lo:.2f}, {hi:.2f}] of {count} episodes")

# %% [markdown]
# ORCA humans who see a standing robot still take only *half* of the avoiding (ORCA is reciprocal:
# it expects the other agent to do its share), which is why a very dense scene such as `univ` can
# still push one into it.
#
# ## What the robot sees
# The policies were trained among 5 (`general_dense`) or 10 (`dense`) humans. Here they see the
# nearest 5 or 10 pedestrians within `SENSING_RANGE` of the robot, through the networks' own masks;
# a pedestrian keeps its slot while it stays among the nearest, as a tracker's identity would, so a
# recurrent network's memory follows one person. The tree search's state predictor is out of its
# training distribution here too: it learned ORCA humans, not people. The explorer below shows one
# test episode at a time: every pedestrian on the scene in grey, those the robot sees in colour; an
# episode is run when first asked for, so a new scene, episode, method or mode takes a second. (The
# controls need a live kernel: until the cell has run, a line of text such as `VBox(children=(HBox(...`
# stands where they will be.)

# %%
real_crowd_explorer()

# %% [markdown]
# ## Every shipped policy among real people
# `python -m mibe_lab.results.real_crowds` evaluates ORCA and every shipped run of both simulated
# scenes (the six methods and the three ablation networks, every training seed) on `EPISODES` test
# episodes of each scene, in both modes, and writes `data/results/table_real_<mode>.md` (per scene,
# and over the five together). The cell reads what is stored and says how much of the study that is.

# %%
for mode in ("replay", "orca"):
    stored, planned = real_crowds.stored_share(mode)
    print(f"{mode}: {stored} of {planned} evaluations stored")
    if not stored:
        continue
    ranked = real_claims.ranking(mode)
    for name, s in ranked["rows"].items():
        lo, hi = s["pooled_success_ci"]
        print(f"  {name:8s} success {s['pooled_success']:.3f} [{lo:.3f}, {hi:.3f}] collision "
              f"{s['pooled_collision']:.3f} timeout {s['pooled_timeout']:.3f} ({s['seeds']} seeds, "
              f"{s['episodes']} episodes)")
    order = "keep" if ranked["same_order"] else "do not keep"
    print(f"  the learned general_dense methods {order} their simulated order "
          f"({' > '.join(ranked['simulated'])} in Table 1)")

# %% [markdown]
# Read it with the modes in mind: in `replay` every collision is the robot's (people walk on
# regardless, some faster than the robot's 1 m/s), so the collision rate measures how well a policy
# gets out of the way of people who will not; in `orca` the humans are simulated again, only seeded
# from real starts, goals and speeds, and they cannot see the robot either.
#
# The paired claims (`data/results/claims_real_<mode>.md`) ask three questions by the rules of the
# paper's claims: does the simulator's success order survive, is MIBE-DRL still the safest, does
# the shield keep its collision rate? `real_reading` reads them in a few lines, the same text as
# the README's (it takes about ten seconds: the paired intervals are bootstrapped).

# %%
display(Markdown(real_reading.real_reading()))

# %% [markdown]
# Compare the collision rates with the simulator's: among real people a policy is judged on what it
# never met in training, people who do not give way.
#
# ## Exercise: what the robot sees
# Write `nearest_in_range(robot_xy, positions, k, sensing_range)`: the indices of the `k` nearest
# pedestrians whose centre is within `sensing_range` (inclusive) of the robot, nearest first, ties
# to the lower index. `positions` is `(P, 2)` with NaN rows for people not on the scene.
# `check_nearest_in_range` compares it with `replay.sense`.

# %%
def nearest_in_range(robot_xy, positions, k, sensing_range):
    raise NotImplementedError  # your code here


passed = check_nearest_in_range(nearest_in_range)

# %% [markdown]
# ### Solution
# A worked answer is `mibe_lab.exercises.solutions.nearest_in_range`; the hidden cell below checks it
# with the same checker (expand it once you have tried).

# %% jupyter={"source_hidden": true}
# NBVAL_CHECK_OUTPUT
assert check_nearest_in_range(solutions.nearest_in_range)

# %% [markdown]
# ## Summary
# * The recordings become scenes of the same environment: `mibe-lab evaluate --scenario zara1
#   [--human-mode orca] --method mibe --checkpoint data/checkpoints/general_dense/mibe.pt`.
# * An episode is fixed by its seed; people who appear next to the robot are excused for
#   `GRACE_STEPS` steps; a policy sees the nearest 5 or 10 within `SENSING_RANGE`.
# * Replayed people cannot react: a collision is the robot's fault, and a robot that stands still is
#   hit. ORCA humans seeded from the recording can be made to see the robot.
# * The study's tables (`data/results/table_real_*.md`) give every shipped policy's rates with seed
#   spreads and pooled intervals, and the social metrics of lesson 11's behaviour table.
