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
# # 01 · Crowd simulation with ORCA
#
# **What you will learn:** how ORCA picks a velocity from half-planes, and why a robot the humans cannot see breaks its reciprocity. **Needs:** lesson 00. **Time:** about 40 minutes.
#
# Every pedestrian in this package's experiments is an **ORCA** agent (Optimal Reciprocal
# Collision Avoidance, van den Berg et al. 2011), as in CrowdNav: each step, each human picks the
# velocity closest to the one that leads straight to its goal among the velocities that cannot
# collide with anybody within the next $\tau = 5$ s, *assuming that everybody else does the same*.
# ORCA is also the paper's model-driven baseline robot.
#
# This notebook opens the box: what ORCA computes (velocity obstacles, half-planes, a linear
# program), what it looks like for one pedestrian of a real crowd, that our float32 port matches the
# C++ RVO2 library, and why the same algorithm fails as a robot policy when the pedestrians cannot
# see the robot.

# %%
# %matplotlib inline
import numpy as np
from IPython.display import display
from matplotlib.figure import Figure

from mibe_lab import settings
from mibe_lab.config import scenario_config
from mibe_lab.evaluate import compute_metrics, format_table, run_episodes
from mibe_lab.policies import make_policy
from mibe_lab.sim.crowd import CrowdSim, preferred_velocity
from mibe_lab.sim.orca import orca_half_planes, orca_velocities
from mibe_lab.viz.notebook import compact_figures
from mibe_lab.viz.orca_explorer import orca_explorer, orca_view
from mibe_lab.viz.orca_plot import orca_decision, plot_half_planes
from mibe_lab.viz.trajectories import human_color

compact_figures()  # small inline PNGs: an 80-dpi, 256-colour palette

# %% [markdown]
# ## 1. Velocity obstacles, truncated at the time horizon
# Take agent $A$ (position $p_A$, radius $r_A$, velocity $v_A$) and a neighbour $B$. If both kept
# their velocities, they would touch within $\tau$ seconds exactly when the relative velocity
# $v_A - v_B$ lies in the **velocity obstacle**
#
# $$VO^\tau_{A|B} = \{\, v \;:\; \exists\, t \in [0, \tau]:\ t\,v \in D(p_B - p_A,\; r_A + r_B) \,\}, $$
#
# where $D(c, r)$ is the disc of centre $c$ and radius $r$. Geometrically it is the cone from the
# origin that grazes the disc $D(p_B - p_A, r_A + r_B)$, cut off at the small disc
# $D\big((p_B - p_A)/\tau,\ (r_A + r_B)/\tau\big)$: relative velocities too slow to close the gap
# within $\tau$ are harmless. A longer horizon makes agents react earlier; a shorter one lets them
# come closer before they swerve.
#
# ## 2. The ORCA half-plane: each agent takes half
# Let $u$ be the smallest change of the relative velocity that takes it out of the obstacle, and
# $n$ the outward normal of the obstacle's boundary at the point where it leaves:
#
# $$u = \Big(\operatorname*{arg\,min}_{v \in \partial VO^\tau_{A|B}} \|v - (v_A - v_B)\|\Big) - (v_A - v_B).$$
#
# ORCA lets **each** agent take **half** of that change. $A$ may choose any velocity in the
# half-plane
#
# $$ORCA^\tau_{A|B} = \{\, v \;:\; \big(v - (v_A + \tfrac12 u)\big)\cdot n \ge 0 \,\}, $$
#
# and $B$ the mirrored half-plane through $v_B - \tfrac12 u$. If both do, their new relative
# velocity is out of $VO^\tau_{A|B}$, collision-free for $\tau$ seconds, and neither has to do all
# the work. (If $A$ and $B$ already overlap, $\tau$ is replaced by the time step $\Delta t$: get
# apart within one step.)
#
# In the code a half-plane is a *line*: a point $v_A + \tfrac12 u$ and a unit direction $d$ (the
# boundary, $n$ turned by $-90°$); the permitted velocities are to the **left** of $d$, i.e.
# $\det(d,\ v - \text{point}) \ge 0$.
#
# ## 3. A linear program, and what happens when it has no solution
# The new velocity is the one closest to the preferred velocity (towards the goal, at most
# $v_{pref}$) that lies in the max-speed disc and in every half-plane:
#
# $$v_A^{new} = \operatorname*{arg\,min}_{v\, \in\, D(0, v_{max})\ \cap\ \bigcap_B ORCA^\tau_{A|B}} \|v - v_A^{pref}\|.$$
#
# RVO2 solves it incrementally (`linearProgram2`: add the lines one by one, closest neighbour
# first; when the current answer violates a new line, the new answer lies *on* that line, a 1-D
# problem). In a crowd the intersection can be **empty**. Then `linearProgram3` takes the velocity
# that violates the worst line the least,
# $\operatorname*{arg\,min}_{v \in D(0, v_{max})} \max_B \operatorname{dist}(v, ORCA^\tau_{A|B})$:
# push every line back at the same speed until a point becomes permitted.

# %% [markdown]
# ## A crowd scene
# A `general_dense` test crowd (5 circle-crossing humans, seed $2{,}000{,}000$) after 8 steps
# (2 s) with a robot that stands still at its start, so the humans only meet each other. The
# simulator feeds ORCA the humans' radii padded by `orca_radius_padding`, as CrowdNav does.

# %%
# NBVAL_CHECK_OUTPUT
config = scenario_config("general_dense")
sim = CrowdSim(config, 1)
sim.reset([2_000_000])
for _ in range(8):
    sim.step(np.zeros((1, 2)))
humans = sim.humans[0].copy()  # (5, 5): px, py, vx, vy, radius
positions, velocities = humans[:, :2], humans[:, 2:4]
radii = humans[:, 4] + config.orca_radius_padding  # what ORCA sees, m
pref = preferred_velocity(positions, sim.human_goals[0], config.v_pref)
orca_settings = dict(neighbor_dist=config.orca_neighbor_dist,
                     max_neighbors=config.orca_max_neighbors,
                     time_horizon=config.orca_time_horizon, dt=config.time_step)
print("ORCA settings:", orca_settings)
for i in range(len(humans)):
    print(f"human {i + 1}: position {np.round(positions[i], 2)}, velocity {np.round(velocities[i], 2)},"
          f" preferred {np.round(pref[i], 2)}")

# %% [markdown]
# ## One human's half-planes
# `orca_half_planes` returns the lines of one agent *from the same compiled helpers the simulator
# runs*, so these are exactly the constraints of human 1's linear program: one line per neighbour,
# closest first.

# %%
# NBVAL_CHECK_OUTPUT
lines = orca_half_planes(positions, velocities, radii, 0, **orca_settings)
new = orca_velocities(positions[None], velocities[None], pref[None], radii[None],
                      np.full((1, len(humans)), config.v_pref), **orca_settings)[0]
print("neighbour  point v+u/2 (m/s)   direction d      |u| (m/s)  det(d, v_new - point)")
for j, p, d in zip(lines["neighbors"], lines["points"], lines["directions"], strict=True):
    u = 2 * (p - velocities[0])
    print(f"human {j + 1}   {np.round(p, 3)}  {np.round(d, 3)}  {np.linalg.norm(u):6.3f}"
          f"     {d[0] * (new[0, 1] - p[1]) - d[1] * (new[0, 0] - p[0]):+.3f}")
print("preferred", np.round(pref[0], 3), "-> new velocity", np.round(new[0], 3))
print("the simulator's next velocity is the same:",
      np.array_equal(new, sim.human_velocities()[0]))

# %% [markdown]
# The last column is the signed distance of the chosen velocity into each half-plane's permitted
# side ($\ge 0$ is permitted; $0$ means the velocity sits on that line). In velocity space
# (right): each neighbour's line, its forbidden side shaded in its colour, the $\times$ at
# $v + u/2$, the max-speed disc (dashed) and the permitted region (white, outlined). The dashed
# arrow is the preferred velocity, the star the velocity ORCA picks: the closest permitted one.

# %%
labels = [str(i + 1) for i in range(len(humans))]
drawn = plot_half_planes(positions, velocities, radii, 0, pref[0], config.v_pref,
                         show_scene=True, labels=labels, **orca_settings)
display(drawn["figure"])

# %% [markdown]
# Is the star really the closest permitted velocity? A brute-force check: try every velocity on a
# 2 mm/s grid, keep those in the disc and left of every line, and take the closest to $v^{pref}$.

# %%
# NBVAL_CHECK_OUTPUT
axis = np.linspace(-1, 1, 1001)  # 2 mm/s spacing
grid = np.stack(np.meshgrid(axis, axis), -1).reshape(-1, 2)
d, p = lines["directions"], lines["points"]
side = d[None, :, 0] * (grid[:, None, 1] - p[None, :, 1]) - d[None, :, 1] * (grid[:, None, 0] - p[None, :, 0])
ok = (np.linalg.norm(grid, axis=1) <= config.v_pref) & (side >= 0).all(1)
best = grid[ok][np.linalg.norm(grid[ok] - pref[0], axis=1).argmin()]
print(f"{ok.sum()} of {len(grid)} grid velocities are permitted")
print("closest permitted grid velocity", np.round(best, 3), " ORCA's answer", np.round(new[0], 3))
print("they agree to within 1 cm/s:", bool(np.abs(best - new[0]).max() <= 0.01))

# %% [markdown]
# ## When no velocity is permitted
# A hand-made squeeze: agent 0 walks right at 0.5 m/s and wants 1 m/s, agent 1 comes head-on,
# agents 2 and 3 close in from the sides and agent 4 catches up from behind. The half-planes
# leave no velocity in the disc, so `linearProgram3` picks the least-bad one: it slows down to the
# point where the violations of the lines of 1, 2 and 3 are equal (and as small as they can be).

# %%
# NBVAL_CHECK_OUTPUT
squeeze_pos = np.array([[0.0, 0.0], [1.5, 0.0], [0.9, 1.0], [0.9, -1.0], [-1.2, 0.0]])
squeeze_vel = np.array([[0.5, 0.0], [-1.0, 0.0], [-0.3, -0.7], [-0.3, 0.7], [1.0, 0.0]])
squeeze = plot_half_planes(squeeze_pos, squeeze_vel, np.full(5, 0.31), 0, np.array([1.0, 0.0]), 1.0,
                           show_scene=True, scene_extent=2.5, **orca_settings)
print("feasible:", squeeze["feasible"], " new velocity:", np.round(squeeze["new_velocity"], 3))
off = squeeze["new_velocity"] - squeeze["points"]
violation = -(squeeze["directions"][:, 0] * off[:, 1] - squeeze["directions"][:, 1] * off[:, 0])
for j, v in zip(squeeze["neighbors"], violation, strict=True):
    print(f"  line of agent {j}: violated by {v:.3f} m/s")

# %%
display(squeeze["figure"])

# %% [markdown]
# This is not a corner case: in `general_dense` crowds (robot standing still) about 0.5% of the
# humans' decisions, in `dense` about 2%, end in `linearProgram3`. It is also where a float64 port
# would drift from RVO2 by up to metres per second (the problem is ill-conditioned), which is why
# `mibe_lab.sim.orca` repeats RVO2's float32 arithmetic operation by operation.
#
# ## The port matches RVO2
# The tests compare `orca_velocities` with the C++ library (its Python bindings `pyrvo`) on
# thousands of random crowds. A small live version: 40 steps of the crowd above, where every step
# we hand the same state to a fresh `RVOSimulator` and compare its new velocities with ours.

# %%
try:
    import pyrvo
except ImportError:
    pyrvo = None
    print("pyrvo is not installed: skipping the live comparison (tests/sim/test_orca.py runs it)")


def rvo2_velocities(positions, velocities, prefs, radius, max_speed, settings_):
    """One RVO2 doStep from the given state; returns the (N, 2) new velocities."""
    rvo = pyrvo.RVOSimulator()
    rvo.set_time_step(settings_["dt"])
    for k in range(len(positions)):
        rvo.add_agent(tuple(positions[k]), settings_["neighbor_dist"], settings_["max_neighbors"],
                      settings_["time_horizon"], settings_["time_horizon"], radius, max_speed,
                      tuple(velocities[k]))
        rvo.set_agent_pref_velocity(k, tuple(prefs[k]))
    rvo.do_step()
    return np.array([rvo.get_agent_velocity(k).to_tuple() for k in range(len(positions))])


if pyrvo is not None:
    check = CrowdSim(config, 1)
    check.reset([2_000_000])
    worst, steps = 0.0, 0
    while steps < 40 and not check.done[0]:
        h = check.humans[0]
        theirs = rvo2_velocities(h[:, :2], h[:, 2:4],
                                 preferred_velocity(h[:, :2], check.human_goals[0], config.v_pref),
                                 config.human_radius + config.orca_radius_padding, config.v_pref,
                                 orca_settings)
        worst = max(worst, float(np.abs(check.human_velocities()[0] - theirs).max()))
        check.step(np.zeros((1, 2)))
        steps += 1
    print(f"{steps} steps x 5 humans: largest |mibe_lab - RVO2| = {worst:.1e} m/s")

# %% [markdown]
# ## The invisible robot breaks reciprocity
# Now let the *robot* run ORCA (`make_policy("orca", config)`): it sees every human and builds a
# half-plane for each, assuming, like every ORCA agent, that the human will take its half
# $-\tfrac12 u$ of the avoidance. But in CrowdNav's setting the humans **cannot see the robot**:
# their ORCA runs among themselves only, so they take none of it.
#
# We follow test episode $2{,}000{,}000$ with the ORCA robot. At each step we give `orca_decision`
# the scene as `OrcaPolicy.act` builds it (robot first, radii padded), pick the human whose line
# asks for the largest change $|u|$, and measure which fraction of $u$ that human actually took
# in the step: $\text{share} = -\Delta v_{human}\cdot u / |u|^2$. Reciprocity assumes $0.5$. (The
# first second, while the humans accelerate from rest towards their goals, is left out.)

# %%
# NBVAL_CHECK_OUTPUT
robot_policy = make_policy("orca", config)
episode = CrowdSim(config, 1)
episode.reset([2_000_000])
robot_policy.reset(1)
snapshots = {}
print("step  time  robot's LP  human  |u| (m/s)  assumed share  actual share  closest gap (m)")
while not episode.done[0]:
    robot, people = episode.robot[0].copy(), episode.humans[0].copy()
    scene = (np.vstack([robot[:2], people[:, :2]]), np.vstack([robot[2:4], people[:, 2:4]]),
             np.concatenate([[robot[4]], people[:, 4]]) + config.orca_radius_padding)
    robot_pref = preferred_velocity(robot[:2], robot[5:7], config.v_pref)
    decision = orca_decision(*scene, 0, robot_pref, robot[7], **orca_settings)
    step = int(episode.steps[0])
    snapshots[step] = scene, robot_pref, robot[7]
    events = episode.step(robot_policy.act(episode.robot, episode.humans))
    assert np.allclose(episode.robot[0, 2:4], decision["new_velocity"])  # same velocity as the policy
    u = 2 * (decision["points"] - robot[2:4])
    k = int(np.linalg.norm(u, axis=1).argmax())
    j = decision["neighbors"][k] - 1  # scene index -> human index
    dv = episode.humans[0, j, 2:4] - people[j, 2:4]
    share = -dv @ u[k] / (u[k] @ u[k])
    if step >= 4:
        lp = "feasible" if decision["feasible"] else "LP3"
        print(f"{step:4d}  {step * config.time_step:4.2f}  {lp:>10}  {j + 1:5d}  "
              f"{np.linalg.norm(u[k]):9.3f}  {0.5:13.1f}  {share:12.3f}  {events.min_separation[0]:15.3f}")
print("outcome:", "collision" if events.collision[0] else "no collision",
      f"at {episode.time[0]:.2f} s")

# %% [markdown]
# Two things go wrong at once. The humans' share is never near $0.5$: early on it is even
# negative (human 3, busy avoiding the other humans, turns further into the robot's way), then it
# settles at zero, and the gap closes until they collide. And from step 4 on the robot's own linear program is infeasible: the five
# humans converge on the centre of the circle, where the robot is, and `linearProgram3` picks the
# velocity that violates the worst lines least, a compromise that only works if the humans do their
# half too. Here is the robot's velocity space at step 11 (2.75 s): the lines of humans 3, 4 and 5
# cross just in front of it, each placed as if that human would move out of the way.

# %%
scene, robot_pref, robot_speed = snapshots[11]
robot_drawn = plot_half_planes(
    *scene, 0, robot_pref, robot_speed, show_scene=True, labels=["R"] + labels,
    colors=["black"] + [human_color(i) for i in range(len(humans))], **orca_settings)
display(robot_drawn["figure"])

# %% [markdown]
# The same mismatch, averaged over the 500 test crowds every method in this package meets. A
# larger `safety_space` (an extra radius the robot adds to itself and every human in its ORCA) is
# the classical patch: it makes the robot act as if everyone were bigger, so it starts yielding
# earlier and keeps a margin for the half the humans never take.

# %%
# NBVAL_CHECK_OUTPUT
rows = {}
for name, space in (("orca", 0.0), ("orca, safety_space 0.15", 0.15)):
    records = run_episodes(make_policy("orca", config, safety_space=space), config, 500)
    rows[name] = compute_metrics(records)
print(format_table(rows))

# %% [markdown]
# A padding is a blunt fix: it costs time and makes the robot freeze in dense crowds, and it still
# cannot know *which* human will not yield. That gap (reciprocity assumed, none delivered) is what
# the learned policies of the later notebooks close: they learn from experience how these humans
# actually move. The curve below sweeps the padding (fast mode uses fewer episodes, so its curve
# is noisier).

# %%
episodes = settings.fast_or(500, 100)
spaces = [0.0, 0.05, 0.1, 0.15, 0.2, 0.3]
sweep = [compute_metrics(run_episodes(make_policy("orca", config, safety_space=s), config, episodes))
         for s in spaces]
fig = Figure(figsize=(6.5, 3.2), layout="constrained")
ax = fig.add_subplot()
for key, color in (("collision_rate", "tab:red"), ("success_rate", "tab:green"), ("timeout_rate", "0.5")):
    rate = np.array([m[key] for m in sweep])
    lo, hi = np.array([m[f"{key}_ci"] for m in sweep]).T
    ax.plot(spaces, rate, "o-", color=color, label=key.replace("_", " "))
    ax.fill_between(spaces, lo, hi, color=color, alpha=0.15)
ax.set(xlabel="safety_space (m)", ylabel="rate (95% Wilson interval)", ylim=(0, 1),
       title=f"ORCA robot, general_dense, {episodes} test episodes per point")
ax.legend(fontsize=8)
display(fig)

# %% [markdown]
# ## Explore
# Move human 1 around the crowd and turn its velocity: the half-planes move with it. Things to
# try: place it right in front of another human (a line through the middle of the disc), give it
# zero speed (every line passes through $v + u/2$, so the lines move with $v$), or walk it into
# human 4 to see the overlap rule and the infeasible case. (The sliders need a live kernel: until the cell has run, a line of text such as `VBox(children=(HBox(...` stands where the sliders will be. Below them, one fixed
# setting drawn with the same `orca_view`: human 1 moved into the path of human 5, where only a
# thin slice of its disc stays permitted and it turns left of its preferred velocity.)

# %%
orca_explorer(positions, velocities, radii, 0, pref_velocity=pref[0], max_speed=config.v_pref,
              labels=labels, **orca_settings)

# %%
# NBVAL_CHECK_OUTPUT
fig, moved = orca_view(positions, velocities, radii, 0, x=0.8, y=0.7, heading=-90.0,
                       pref_velocity=pref[0], max_speed=config.v_pref, labels=labels, **orca_settings)
print("human 1 at", moved["positions"][0], "-> lines for humans", moved["neighbors"] + 1,
      "feasible:", moved["feasible"])
print("preferred", np.round(pref[0], 3), "-> new velocity", np.round(moved["new_velocity"], 3))

# %%
display(fig)

# %% [markdown]
# ## Summary
# * The velocity obstacle $VO^\tau_{A|B}$ holds the relative velocities that lead to contact within
#   the horizon $\tau$: a cone towards $B$, truncated at $(p_B - p_A)/\tau$.
# * $u$ is the smallest change that leaves it; ORCA asks each agent for half of it, which gives
#   one half-plane per neighbour through $v_A + \tfrac12 u$ (`orca_half_planes` returns them, from
#   the simulator's own kernel).
# * The new velocity is the closest one to $v^{pref}$ in the max-speed disc and all half-planes (a
#   2-D linear program); when the half-planes leave nothing, `linearProgram3` minimises the worst
#   violation. Our float32 port repeats RVO2 operation for operation and matches it, including
#   that ill-conditioned fallback.
# * The robot is invisible to ORCA humans, so a robot that runs ORCA does half the avoidance and
#   nobody does the other half: it collides in most test crowds, and padding helps only partly.

# %% [markdown]
# ## Exercises
# 1. **Inside every half-plane.** Write `permitted(directions, points, velocity)`: True when
#    `velocity` lies on the permitted side (left, $\det(d, v - \text{point}) \ge 0$) of every line.
#    `check_permitted` tries it on the lines of random crowds.
# 2. **Truncation.** In the head-on scene of two agents (at $(\mp 1, 0)$, velocities
#    $(\pm 1, 0)$, radii $0.3$) contact would happen after $0.7$ s. Show that with $\tau = 0.5$ s
#    neither agent changes its velocity, while with $\tau = 1$ s both swerve.
# 3. **Half each.** In the same scene with $\tau = 5$ s, show that the two velocity changes are
#    exactly opposite and that each equals $\tfrac12 u$, where $u = 2\,(\text{point} - v_A)$ from
#    `orca_half_planes`.
# 4. **The constraints hold.** For every human of the crowd scene above whose linear program is
#    feasible, check that its new velocity lies on the permitted side of each of its half-planes.
# 5. **Padding.** On 200 test episodes, check that `safety_space=0.3` gives the ORCA robot fewer
#    collisions than no padding.
#
# The checker takes exercise 1; the hidden solution cell works 2-5.

# %%
from mibe_lab.exercises import check_permitted, solutions


def permitted(directions, points, velocity):
    raise NotImplementedError  # your code here


passed = check_permitted(permitted)

# %% [markdown]
# ### Solution
# A worked answer is `mibe_lab.exercises.solutions.permitted`; the hidden cell below checks it with the same checker (expand it once you have tried).

# %% jupyter={"source_hidden": true}
# NBVAL_CHECK_OUTPUT
assert check_permitted(solutions.permitted)
# 2. truncation at tau
head_pos = np.array([[[-1.0, 0.0], [1.0, 0.0]]])
head_vel = np.array([[[1.0, 0.0], [-1.0, 0.0]]])
args = (head_pos, head_vel, head_vel, np.full((1, 2), 0.3), np.ones((1, 2)))
assert np.allclose(orca_velocities(*args, time_horizon=0.5), head_vel)
assert not np.allclose(orca_velocities(*args, time_horizon=1.0), head_vel)
# 3. each agent takes half of u
swerve = orca_velocities(*args, time_horizon=5.0)[0] - head_vel[0]
assert np.allclose(swerve[0], -swerve[1], atol=1e-6)
line = orca_half_planes(head_pos[0], head_vel[0], np.full(2, 0.3), 0, time_horizon=5.0)
u = 2 * (line["points"][0] - head_vel[0, 0])
assert np.allclose(swerve[0], u / 2, atol=1e-6)
# 4. every feasible human's new velocity respects its half-planes
for i in range(len(humans)):
    dec = orca_decision(positions, velocities, radii, i, pref[i], config.v_pref, **orca_settings)
    if dec["feasible"]:
        off = dec["new_velocity"] - dec["points"]
        assert np.all(dec["directions"][:, 0] * off[:, 1] - dec["directions"][:, 1] * off[:, 0] >= -1e-5)
# 5. padding lowers the collision rate
rate = {s: compute_metrics(run_episodes(make_policy("orca", config, safety_space=s), config, 200))["collision_rate"]
        for s in (0.0, 0.3)}
assert rate[0.3] < rate[0.0]
print("all checks passed")
