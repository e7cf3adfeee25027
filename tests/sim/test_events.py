import numpy as np
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from mibe_lab.sim.events import closest_approach, step_events

coord = st.floats(-5, 5, allow_nan=False)


def _state(px, py, vx=0.0, vy=0.0):
    return np.array([[px, py, vx, vy, 0.3, 0.0, 4.0, 1.0, 0.0]])


def test_head_on_pass_through_closest_is_zero():
    # robot (0,-1)->(0,1), human (0,1)->(0,-1): they meet at the origin halfway
    d = closest_approach(
        np.array([[0, -1.0]]), np.array([[0, 1.0]]), np.array([[[0, 1.0]]]), np.array([[[0, -1.0]]])
    )
    np.testing.assert_allclose(d, [[0.0]], atol=1e-12)


def test_parallel_motion_keeps_distance():
    d = closest_approach(
        np.array([[0, 0.0]]), np.array([[1, 0.0]]), np.array([[[0, 2.0]]]), np.array([[[1, 2.0]]])
    )
    np.testing.assert_allclose(d, [[2.0]])


def test_events_precedence_and_discomfort():
    humans = np.array([[[1.0, 0.0, 0, 0, 0.3]]])
    # surface distance 1 - 0.6 = 0.4 > 0.2: nothing
    e = step_events(_state(0, 0), humans, _state(0, 0), humans)
    assert not (e.collision[0] or e.discomfort[0] or e.success[0])
    np.testing.assert_allclose(e.min_separation, [0.4])
    # 0.7 m apart: surface 0.1 < 0.2: discomfort
    e = step_events(_state(0.3, 0), humans, _state(0.3, 0), humans)
    assert e.discomfort[0] and not e.collision[0]
    # at the goal but colliding: collision wins, no success
    at_goal = _state(0, 4)
    h = np.array([[[0.0, 4.2, 0, 0, 0.3]]])
    e = step_events(at_goal, h, at_goal, h, timed_out=np.array([True]))
    assert e.collision[0] and not e.success[0] and not e.timeout[0]


def test_mask_ignores_absent_humans():
    humans = np.array([[[0.1, 0.0, 0, 0, 0.3], [3.0, 0.0, 0, 0, 0.3]]])
    e = step_events(_state(0, 0), humans, _state(0, 0), humans, mask=np.array([[False, True]]))
    assert not e.collision[0]
    np.testing.assert_allclose(e.min_separation, [2.4])


def test_torch_matches_numpy():
    rng = np.random.default_rng(0)
    r0, r1 = _state(0, 0), _state(0.2, 0.1)
    h0 = np.concatenate([rng.uniform(-2, 2, (1, 4, 4)), np.full((1, 4, 1), 0.3)], -1)
    h1 = h0.copy()
    h1[..., :2] += 0.2
    a = step_events(r0, h0, r1, h1)
    b = step_events(*(torch.tensor(x) for x in (r0, h0, r1, h1)))
    np.testing.assert_allclose(a.separation, b.separation.numpy())
    assert a.collision[0] == bool(b.collision[0])


@settings(max_examples=200, deadline=None)
@given(coord, coord, coord, coord, coord, coord, coord, coord)
def test_closest_never_exceeds_endpoints(a, b, c, d, e, f, g, h):
    d_min = closest_approach(
        np.array([[a, b]]), np.array([[c, d]]), np.array([[[e, f]]]), np.array([[[g, h]]])
    )[0, 0]
    start = np.hypot(e - a, f - b)
    end = np.hypot(g - c, h - d)
    assert np.isfinite(d_min) and 0 <= d_min <= min(start, end) + 1e-9
