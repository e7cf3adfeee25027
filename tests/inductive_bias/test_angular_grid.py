import math

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from mibe_lab.inductive_bias.angular_grid import angular_grid, append_angular_grid, sector_index
from mibe_lab.state import robot_centric, to_world

U, R = 12, 3.0
SECTOR = 2 * math.pi / U


def test_hand_computed_grid():
    # humans 0 (0, 0), 1 (1, 0), 2 (0, 2); sectors are 30 degrees wide, sector 0 starts along +x
    positions = np.array([[[0.0, 0.0], [1.0, 0.0], [0.0, 2.0]]])
    grid = angular_grid(positions)
    expected = np.full((1, 3, U), R)
    expected[0, 0, 0] = 1.0  # 1 from 0: angle 0 -> sector 0, distance 1
    expected[0, 0, 3] = 2.0  # 2 from 0: angle pi/2 -> sector 3 (90 / 30), distance 2
    expected[0, 1, 6] = 1.0  # 0 from 1: angle pi -> sector 6
    expected[0, 1, 3] = math.sqrt(5)  # 2 from 1: offset (-1, 2), atan2 = 116.6 deg -> sector 3
    # 0 from 2: offset (0, -2), 270 deg -> sector 9, distance 2; 1 from 2: offset (1, -2),
    # 296.6 deg -> sector 9 too, distance sqrt(5): the sector keeps the nearer one (eq. 5)
    expected[0, 2, 9] = 2.0
    np.testing.assert_allclose(grid, expected)


def test_cap_and_sector_edges():
    eps = 1e-9
    others = [
        (2.0, 0.0),  # angle 0: first sector, distance 2
        (R + 0.5, 1e-3),  # beyond the disc, sector 0 too: capped, the nearer one wins anyway
        (math.cos(SECTOR + eps), math.sin(SECTOR + eps)),  # just past the 0/1 boundary: sector 1
        (1.5 * math.cos(SECTOR - 2 * eps), 1.5 * math.sin(SECTOR - 2 * eps)),  # just before: 0
        (4.0 * math.cos(5.5 * SECTOR), 4.0 * math.sin(5.5 * SECTOR)),  # alone, beyond: capped
        (1.0, -1e-12),  # a hair below the x-axis: angle 2 pi - 1e-12, the last sector
    ]
    positions = np.array([[[0.0, 0.0], *others]])
    grid = angular_grid(positions)[0, 0]
    assert grid[0] == pytest.approx(1.5)
    assert grid[1] == pytest.approx(1.0)
    assert grid[5] == R
    assert grid[11] == pytest.approx(1.0)
    assert grid.max() <= R


def test_sector_index_range():
    # half-open sectors: angles 0, pi/2, pi, 3 pi/2 open sectors 0, 3, 6, 9; a hair below the
    # x-axis is 2 pi - 1e-300, which rounds to 2 pi and must still land in the last sector
    dx = np.array([1.0, 1.0, -1.0, 0.0, 0.0])
    dy = np.array([0.0, -1e-300, 0.0, 1.0, -1.0])
    np.testing.assert_array_equal(sector_index(dx, dy), [0, 11, 6, 3, 9])


def test_masked_humans_are_invisible_and_get_the_cap():
    positions = np.array([[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]])
    mask = np.array([[True, False, True]])
    grid = angular_grid(positions, mask)
    np.testing.assert_allclose(grid[0, 1], R)  # its own grid: isolated human
    np.testing.assert_allclose(grid[:, [0, 2]], angular_grid(positions[:, [0, 2]]))


def random_scenes(seed, batch=6, humans=5, spread=2.5):
    return np.random.default_rng(seed).uniform(-spread, spread, (batch, humans, 2))


def clear_of_boundaries(positions, margin=1e-6):
    """True when no pair lies within ``margin`` rad of a sector boundary."""
    offset = positions[:, None] - positions[:, :, None]
    angle = np.arctan2(offset[..., 1], offset[..., 0]) % (2 * math.pi)
    off = np.abs((angle / SECTOR) - np.round(angle / SECTOR)) * SECTOR
    n = positions.shape[1]
    return bool((off[:, ~np.eye(n, dtype=bool)] > margin).all())


@pytest.mark.parametrize("seed", range(5))
def test_translation_invariance_and_rotation_shifts_sectors(seed):
    positions = random_scenes(seed)
    assert clear_of_boundaries(positions)
    grid = angular_grid(positions)
    np.testing.assert_allclose(angular_grid(positions + np.array([3.7, -1.2])), grid, atol=1e-9)
    for k in (1, 4, 7):
        c, s = math.cos(k * SECTOR), math.sin(k * SECTOR)
        rotated = np.stack(
            [c * positions[..., 0] - s * positions[..., 1], s * positions[..., 0] + c * positions[..., 1]], -1
        )
        # a neighbour in sector u moves to sector u + k
        np.testing.assert_allclose(angular_grid(rotated), np.roll(grid, k, -1), atol=1e-9)


@pytest.mark.parametrize("seed", range(5))
def test_world_rotation_through_robot_centric_leaves_grid_unchanged(seed):
    rng = np.random.default_rng(100 + seed)
    # px, py, vx, vy | radius | gx, gy | v_pref | theta
    robot = np.concatenate(
        [
            rng.uniform(-3, 3, (4, 4)),
            np.full((4, 1), 0.3),
            rng.uniform(-3, 3, (4, 2)),
            np.ones((4, 1)),
            rng.uniform(-3, 3, (4, 1)),
        ],
        -1,
    )
    humans = np.concatenate([rng.uniform(-3, 3, (4, 6, 4)), np.full((4, 6, 1), 0.3)], -1)
    grid = angular_grid(robot_centric(robot, humans)[1][..., :2])
    assert clear_of_boundaries(robot_centric(robot, humans)[1][..., :2])
    angle, shift = rng.uniform(0, 2 * math.pi), rng.uniform(-5, 5, 2)
    c, s = math.cos(angle), math.sin(angle)

    def move(xy):  # rotate about the origin, then translate
        x, y = to_world(xy[..., 0], xy[..., 1], c, s)
        return np.stack([x, y], -1) + shift

    robot2, humans2 = robot.copy(), humans.copy()
    robot2[:, 0:2], robot2[:, 5:7] = move(robot[:, 0:2]), move(robot[:, 5:7])
    robot2[:, 2:4] = move(robot[:, 2:4]) - shift
    humans2[..., 0:2], humans2[..., 2:4] = move(humans[..., 0:2]), move(humans[..., 2:4]) - shift
    np.testing.assert_allclose(angular_grid(robot_centric(robot2, humans2)[1][..., :2]), grid, atol=1e-9)


@pytest.mark.parametrize("dtype", [torch.float64, torch.float32])
def test_numpy_and_torch_agree(dtype):
    positions = random_scenes(7, batch=8, humans=6)
    mask = np.random.default_rng(7).uniform(size=(8, 6)) > 0.2
    assert clear_of_boundaries(positions, margin=1e-4)
    expected = angular_grid(positions, mask)
    got = angular_grid(torch.tensor(positions, dtype=dtype), torch.tensor(mask))
    assert got.dtype == dtype
    np.testing.assert_allclose(got.numpy(), expected, rtol=1e-5)


def test_append_angular_grid_extends_the_state():
    feats = np.random.default_rng(3).normal(size=(2, 4, 7))
    extended = append_angular_grid(feats)
    assert extended.shape == (2, 4, 7 + U)
    np.testing.assert_array_equal(extended[..., :7], feats)
    np.testing.assert_allclose(extended[..., 7:], angular_grid(feats[..., :2]))
    as_torch = append_angular_grid(torch.tensor(feats))
    np.testing.assert_allclose(as_torch.numpy(), extended)


@settings(max_examples=150, deadline=None)
@given(
    points=st.lists(st.tuples(st.floats(-5, 5), st.floats(-5, 5)), min_size=1, max_size=6),
    duplicate=st.booleans(),
    sectors=st.integers(1, 16),
    radius=st.floats(0.1, 5),
)
def test_property_finite_and_bounded(points, duplicate, sectors, radius):
    if duplicate:
        points = points + [points[0]]  # coincident humans
    positions = np.array([points], dtype=np.float64)
    grid = angular_grid(positions, sectors=sectors, radius=radius)
    assert grid.shape == (1, len(points), sectors)
    assert np.isfinite(grid).all()
    assert (grid >= 0).all() and (grid <= radius).all()
    distinct = len(set(points)) == len(points)
    if distinct:
        assert (grid > 0).all()
    else:  # a neighbour on the same spot: distance 0 in sector 0 (atan2(0, 0) = 0)
        assert (grid[0, :, 0] == 0).any()


def test_bad_input_raises_naming_the_value():
    with pytest.raises(ValueError, match=r"\(1, 3, 3\)"):
        angular_grid(np.zeros((1, 3, 3)))
    with pytest.raises(ValueError, match=r"\(1, 2\)"):
        angular_grid(np.zeros((1, 3, 2)), np.ones((1, 2), bool))
    with pytest.raises(ValueError, match="sectors=0"):
        angular_grid(np.zeros((1, 3, 2)), sectors=0)
    with pytest.raises(ValueError, match="radius=-1"):
        angular_grid(np.zeros((1, 3, 2)), radius=-1.0)
