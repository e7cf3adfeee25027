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
# # 04 · The angular pedestrian grid (eq. 5-6)
#
# **What you will learn:** the angular pedestrian grid (eq. 5-6): how each human's neighbours are counted in sectors. **Needs:** lesson 00. **Time:** about 25 minutes.
#
# Pedestrians avoid each other, so how a person will move depends on who is around *them*, not only
# on who is around the robot. CADRL and SARL describe each human by their own state alone. MIBE-DRL
# appends to each human's state a compact picture of their neighbourhood, the **angular pedestrian
# grid** (APG): around human $i$ a disc of radius $d_{huma}$ is cut into $U$ equal sectors, and
# each sector records how close the nearest other pedestrian in it is (eq. 5-6):
#
# $$I_{i,u}^t = \min\!\Big(d_{huma},\ \min\{\alpha_{i,j}^t \mid j \in \rho_{i,u}^t\}\Big),\qquad
#   \rho_{i,u}^t = \Big\{ j \in \{1,\dots,N\}\setminus\{i\} \ \Big|\ \beta_{i,j}^t \in
#   \Big[\tfrac{2\pi(u-1)}{U}, \tfrac{2\pi u}{U}\Big] \Big\}$$
#
# where $(\alpha_{i,j}^t, \beta_{i,j}^t)$ are the polar coordinates of pedestrian $j$ around $i$. The
# extended state is $\tilde s_i^t = [p_i^t, v_i^t, r_i, I_i^t]$. The paper uses $U = 12$ and
# $d_{huma} = 3$ m. Small values mean "someone is close in that direction".

# %%
# %matplotlib inline
import numpy as np
from IPython.display import display

from mibe_lab.config import scenario_config
from mibe_lab.inductive_bias.angular_grid import angular_grid, append_angular_grid, sector_index
from mibe_lab.rollout import reference_scene
from mibe_lab.state import robot_centric, to_world
from mibe_lab.viz.grid_plot import angular_grid_explorer, angular_grid_view
from mibe_lab.viz.notebook import compact_figures

compact_figures()  # small inline PNGs: an 80-dpi, 256-colour palette

# %% [markdown]
# ## A scene
# The reference scene (`mibe_lab.rollout.reference_scene`) of the `dense` scene: test crowd 0 (5
# circle-crossing and 5 square-crossing humans, seed $2{,}000{,}000$) after 8 steps of the ORCA robot.

# %%
# NBVAL_CHECK_OUTPUT
config = scenario_config("dense")
sim = reference_scene(config)
robot, humans = sim.robot.copy(), sim.humans.copy()
print("robot", np.round(robot[0, :2], 2), "humans:")
print(np.round(humans[0, :, :2], 2))

# %% [markdown]
# **How the equations are read** (`angular_grid` module docstring, each choice tested):
# * $\alpha_{i,j}$ is the **centre-to-centre** distance, as eq. 5-6 define it (the paper stresses
#   that the APG depends on positions only; radii are not an input).
# * **Sectors** are half-open, $[2\pi u/U, 2\pi(u+1)/U)$ with $u$ from 0 (the printed closed
#   intervals overlap on their boundaries).
# * **Frame**: angles are measured in the robot-centric frame (x-axis towards the robot's goal), so
#   sector 0 starts along the goal direction and the grid does not change when the whole world is
#   rotated or shifted.
# * **Padding**: an absent human appears in nobody's grid and its own grid is $d_{huma}$ everywhere
#   (an isolated human), never zeros (which would mean "touched from every side").
#
# ## The grid of one human (the paper's Fig. 3)
# Each wedge is shaded by how close its nearest neighbour is; the black arc in a wedge sits at the
# value $I_{i,u}$; dotted lines join the human to everybody else. Human numbers are those of the
# graph in notebook 06 (1 to $N$).

# %%
positions = robot_centric(robot, humans)[1][..., :2]  # (1, N, 2), robot-centric
grid = angular_grid(positions)  # (1, N, U)
centre = int(np.argmax((grid[0] < 3.0).sum(-1)))  # the human with the most occupied sectors
fig, drawn = angular_grid_view(robot[0], humans[0], human=centre)
display(fig)

# %%
# NBVAL_CHECK_OUTPUT
print(f"I_{centre + 1} =", np.round(grid[0, centre], 2))
extended = append_angular_grid(robot_centric(robot, humans)[1])
print("robot-centric human features", robot_centric(robot, humans)[1].shape,
      "-> extended state", extended.shape)

# %% [markdown]
# Where does a neighbour land? Its offset from human $i$ (robot-centric) gives the sector
# $\lfloor \beta_{i,j} / (2\pi/U) \rfloor$ and the distance $\alpha_{i,j}$:

# %%
# NBVAL_CHECK_OUTPUT
offsets = positions[0] - positions[0, centre]  # (N, 2)
sectors = sector_index(offsets[:, 0], offsets[:, 1]).astype(int)
for j in np.argsort(np.hypot(*offsets.T)):
    if j != centre:
        print(f"human {j + 1:2d}: alpha = {np.hypot(*offsets[j]):5.2f} m, sector u = {sectors[j]:2d}")

# %% [markdown]
# ## Invariance
# Rotate the whole world (positions, velocities, the robot's goal and heading) by 1 rad about the
# origin and shift it by (2, -1) m. The robot-centric grid is unchanged, while a grid computed from
# world coordinates would shift its sectors:

# %%
# NBVAL_CHECK_OUTPUT
angle, shift = 1.0, np.array([2.0, -1.0])
c, s = np.cos(angle), np.sin(angle)


def rotate_world(points):
    """Rotate (..., 2) world vectors by `angle`."""
    return np.stack(to_world(points[..., 0], points[..., 1], c, s), -1)


robot_r, humans_r = robot.copy(), humans.copy()
robot_r[:, 0:2] = rotate_world(robot[:, 0:2]) + shift
robot_r[:, 2:4] = rotate_world(robot[:, 2:4])
robot_r[:, 5:7] = rotate_world(robot[:, 5:7]) + shift
robot_r[:, 8] = robot[:, 8] + angle
humans_r[..., 0:2] = rotate_world(humans[..., 0:2]) + shift
humans_r[..., 2:4] = rotate_world(humans[..., 2:4])
grid_r = angular_grid(robot_centric(robot_r, humans_r)[1][..., :2])
world_grid, world_grid_r = angular_grid(humans[..., :2]), angular_grid(humans_r[..., :2])
print("robot-centric grid unchanged:", np.allclose(grid, grid_r))
print("world-frame grid unchanged:  ", np.allclose(world_grid, world_grid_r))

# %% [markdown]
# The same human in the rotated world: the wedges turn with the scene, the vector does not.

# %%
fig, drawn_r = angular_grid_view(robot_r[0], humans_r[0], human=centre, extent=7.0)
display(fig)

# %% [markdown]
# Padding: mark human 1 absent. It disappears from every other grid and its own grid reads
# $d_{huma}$ everywhere.

# %%
# NBVAL_CHECK_OUTPUT
mask = np.ones(humans.shape[:2], dtype=bool)
mask[0, 0] = False
padded = angular_grid(positions, mask)
print("grid of the absent human:", padded[0, 0])
print("grids that changed:", [i + 1 for i in range(humans.shape[1]) if not np.allclose(padded[0, i], grid[0, i])])

# %% [markdown]
# ## Explore
# Change $U$, $d_{huma}$ and the human. With few sectors the grid is coarse but cheap; with many,
# most sectors are empty ($d_{huma}$) and the vector gets sparse. (The sliders need a live kernel:
# until the cell has run, a line of text such as `VBox(children=(HBox(...` stands where the sliders will be.)

# %%
angular_grid_explorer(robot[0], humans[0])

# %% [markdown]
# ## Summary
# * The APG (eq. 5-6) encodes, for every human, the distance to the nearest neighbour in each of $U$
#   directions, capped at $d_{huma}$; appended to the human's state it gives $\tilde s_i$.
# * It depends on positions only and is computed in the robot-centric frame, so it is invariant to
#   rotating or shifting the world.
# * Absent humans get the "isolated" grid $d_{huma}$ and are invisible to the others.

# %% [markdown]
# ## Exercises
# 1. **One human's grid.** Write `angular_grid_of(offsets, sectors, radius)`: the APG of a human whose
#    neighbours sit at `offsets` `(M, 2)` from it (robot-centric), sector $u$ holding the angles
#    $[2\pi u/U, 2\pi(u+1)/U)$ from the $x$-axis. `check_angular_grid` compares it with `angular_grid`.
# 2. Compute $I_{i,u}$ of the sector holding human `centre`'s nearest neighbour by hand.
# 3. With $U = 1$ the grid is a single number. What is it? Check it for every human.
# 4. Verify the invariance for a rotation by $\pi$ (a mirrored scene).

# %%
from mibe_lab.exercises import check_angular_grid, solutions


def angular_grid_of(offsets, sectors, radius):
    raise NotImplementedError  # your code here


passed = check_angular_grid(angular_grid_of)

# %% [markdown]
# ### Solution
# A worked answer is `mibe_lab.exercises.solutions.angular_grid`; the hidden cell below checks it with the same checker (expand it once you have tried).

# %% jupyter={"source_hidden": true}
# NBVAL_CHECK_OUTPUT
assert check_angular_grid(solutions.angular_grid)
# 2. nearest neighbour by hand
distances = np.hypot(*offsets.T)
distances[centre] = np.inf
j = int(distances.argmin())
assert np.isclose(grid[0, centre, sectors[j]], min(distances[j], 3.0))
# 3. U = 1: the nearest neighbour anywhere, capped at d_huma
one = angular_grid(positions, sectors=1)[0, :, 0]
pair = np.hypot(*(positions[0, :, None] - positions[0, None]).transpose(2, 0, 1))
np.fill_diagonal(pair, np.inf)
assert np.allclose(one, np.minimum(pair.min(1), 3.0))
# 4. a half turn
c, s = np.cos(np.pi), np.sin(np.pi)
robot_h, humans_h = robot.copy(), humans.copy()
for cols in (slice(0, 2), slice(2, 4), slice(5, 7)):
    robot_h[:, cols] = np.stack(to_world(robot[:, cols][:, 0], robot[:, cols][:, 1], c, s), -1)
for cols in (slice(0, 2), slice(2, 4)):
    humans_h[..., cols] = np.stack(to_world(humans[..., cols][..., 0], humans[..., cols][..., 1], c, s), -1)
assert np.allclose(angular_grid(robot_centric(robot_h, humans_h)[1][..., :2]), grid)
print("all checks passed")
