"""ORCA port vs. the C++ RVO2 library (pyrvo bindings), plus properties and input checks."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from mibe_lab.sim import orca
from mibe_lab.sim.orca import orca_velocities

pyrvo = pytest.importorskip("pyrvo")

F32 = np.float32


def rvo_new_velocities(pos, vel, pref, radii, vmax, *, dt, nd, mn, th):
    """One RVO2 doStep for one scene; returns (new velocities, new positions) as float32."""
    sim = pyrvo.RVOSimulator()
    sim.set_time_step(float(dt))
    for k in range(len(pos)):
        sim.add_agent(tuple(map(float, pos[k])), float(nd), int(mn), float(th), float(th),
                      float(radii[k]), float(vmax[k]), tuple(map(float, vel[k])))
        sim.set_agent_pref_velocity(k, tuple(map(float, pref[k])))
    sim.do_step()
    v = [sim.get_agent_velocity(k) for k in range(len(pos))]
    return np.array([[a.x, a.y] for a in v], F32)


def clip32(v, vmax):
    """The module's round-off clip, applied to RVO2's output with the same float32 operations."""
    v = np.array(v, F32)
    vmax = np.asarray(vmax, F32)
    sq = v[:, 0] * v[:, 0] + v[:, 1] * v[:, 1]
    hit = sq > vmax * vmax * F32(1.00001)
    inv = F32(1.0) / np.sqrt(sq[hit])
    v[hit, 0] = v[hit, 0] * inv * vmax[hit]
    v[hit, 1] = v[hit, 1] * inv * vmax[hit]
    return v, int(hit.sum())


def random_scenes(rng, n_scenes, n_max=30, lattice=False):
    """Padded batch of random crowds; small boxes make agents overlap (collision + LP3 cases)."""
    shape = (n_scenes, n_max)
    pos, vel, pref = np.zeros(shape + (2,)), np.zeros(shape + (2,)), np.zeros(shape + (2,))
    radii, vmax, mask = np.zeros(shape), np.zeros(shape), np.zeros(shape, bool)
    for c in range(n_scenes):
        n = rng.integers(2, n_max + 1)
        side = rng.choice([0.5, 1.0, 2.0, 4.0, 8.0])
        if lattice:  # exactly equal distances: exercises the neighbour tie order
            pts = np.stack(np.meshgrid(np.arange(5), np.arange(5)), -1).reshape(-1, 2) * 0.5
            pos[c, :n] = pts[rng.choice(len(pts), n, replace=False)]
        else:
            pos[c, :n] = rng.uniform(-side / 2, side / 2, (n, 2))
        radii[c, :n] = rng.uniform(0.1, 0.5, n)
        vmax[c, :n] = rng.uniform(0.5, 2.0, n)
        vel[c, :n] = rng.uniform(-1, 1, (n, 2)) * vmax[c, :n, None]
        pref[c, :n] = rng.uniform(-2, 2, (n, 2))
        mask[c, :n] = True
    return pos, vel, pref, radii, vmax, mask


@pytest.mark.parametrize("seed, dt, nd, mn, th, lattice, n_max", [
    (0, 0.25, 10.0, 10, 5.0, False, 30),
    (1, 0.1, 3.0, 4, 2.0, False, 30),   # neighbour list truncated by count and by range
    (2, 0.5, 1.5, 3, 1.0, False, 30),
    (3, 0.25, 10.0, 3, 5.0, True, 10),  # ties; index order == RVO2's kd-tree order for N <= 10
])
def test_matches_rvo2(seed, dt, nd, mn, th, lattice, n_max):
    rng = np.random.default_rng(seed)
    n_scenes = 700
    pos, vel, pref, radii, vmax, mask = random_scenes(rng, n_scenes, n_max, lattice)
    out, used_lp3 = orca._orca_with_flags(pos, vel, pref, radii, vmax, neighbor_dist=nd,
                                          max_neighbors=mn, time_horizon=th, dt=dt, mask=mask)
    assert np.all(out[~mask] == 0)
    worst, clipped, agents = 0.0, 0, 0
    for c in range(n_scenes):
        n = mask[c].sum()
        args = [a[c, :n].astype(F32) for a in (pos, vel, pref, radii, vmax)]
        ref = rvo_new_velocities(*args, dt=dt, nd=nd, mn=mn, th=th)
        assert np.all(np.isfinite(ref))
        ref, hit = clip32(ref, args[4])
        clipped += hit
        agents += n
        worst = max(worst, float(np.abs(ref - out[c, :n]).max()))
    assert worst <= 1e-5
    # The infeasible linearProgram3 branch must be well covered, and the round-off clip rare.
    assert used_lp3.sum() >= 500 and used_lp3.any(axis=1).sum() >= 100
    assert clipped <= 0.05 * agents


def crossing_scene(rng, n_circle, n_square):
    """CrowdNav-style circle crossing (+ square crossing) humans that start >= 0.62 m apart."""
    starts, goals = [], []
    while len(starts) < n_circle + n_square:
        if len(starts) < n_circle:
            a = rng.uniform(0, 2 * np.pi)
            p = 4.0 * np.array([np.cos(a), np.sin(a)]) + rng.uniform(-0.5, 0.5, 2)
            g = -p
        else:
            p, g = rng.uniform(-5, 5, 2), rng.uniform(-5, 5, 2)
        if all(np.linalg.norm(p - q) >= 0.62 and np.linalg.norm(g - h) >= 0.62
               for q, h in zip(starts, goals, strict=True)):
            starts.append(p)
            goals.append(g)
    return np.array(starts, F32), np.array(goals)


def pref_towards(pos, goals):
    d = goals - pos.astype(np.float64)
    norm = np.linalg.norm(d, axis=-1, keepdims=True)
    return (d / np.maximum(norm, 1.0)).astype(F32)  # vector to goal, capped at unit length


def test_trajectories_match_rvo2():
    rng = np.random.default_rng(7)
    scenes = [crossing_scene(rng, 5, 0), crossing_scene(rng, 5, 5)]
    n_max, dt = 10, F32(0.25)
    # Both scenes in one padded batch: the 5-human one also checks that padding is inert.
    pos = np.zeros((2, n_max, 2), F32)
    goals = np.zeros((2, n_max, 2))
    mask = np.zeros((2, n_max), bool)
    sims = []
    for b, (p0, g) in enumerate(scenes):
        n = len(p0)
        pos[b, :n], goals[b, :n], mask[b, :n] = p0, g, True
        sim = pyrvo.RVOSimulator()
        sim.set_time_step(float(dt))
        for k in range(n):
            sim.add_agent(tuple(map(float, p0[k])), 10.0, 10, 5.0, 5.0, 0.31, 1.0, (0.0, 0.0))
        sims.append(sim)
    vel = np.zeros_like(pos)
    radii, vmax = np.full((2, n_max), 0.31), np.ones((2, n_max))
    worst = 0.0
    for _ in range(200):
        pref = pref_towards(pos, goals)
        vel = orca_velocities(pos, vel, pref, radii, vmax, neighbor_dist=10.0, max_neighbors=10,
                              time_horizon=5.0, dt=0.25, mask=mask).astype(F32)
        pos = (pos + vel * dt).astype(F32)  # RVO2's Agent::update, in float32
        for b, sim in enumerate(sims):
            for k in range(mask[b].sum()):
                sim.set_agent_pref_velocity(k, tuple(map(float, pref[b, k])))
            sim.do_step()
            ref = np.array([sim.get_agent_position(k).to_tuple() for k in range(mask[b].sum())])
            worst = max(worst, float(np.abs(ref - pos[b, :mask[b].sum()]).max()))
    assert worst <= 1e-4
    assert np.abs(pos[~mask]).max() == 0  # padded agents never moved


@st.composite
def crowds(draw):
    """Small batches with coincident agents, zero velocities/radii/speeds and absent agents."""
    b, n = draw(st.integers(1, 2)), draw(st.integers(1, 6))
    grid = st.sampled_from([-0.5, 0.0, 0.25, 0.5])  # coarse values: coincident agents are common
    coord = st.one_of(grid, st.floats(-3, 3))
    speed = st.one_of(st.just(0.0), st.floats(-2, 2))
    return dict(
        positions=draw(hnp.arrays(np.float64, (b, n, 2), elements=coord)),
        velocities=draw(hnp.arrays(np.float64, (b, n, 2), elements=speed)),
        pref_velocities=draw(hnp.arrays(np.float64, (b, n, 2), elements=speed)),
        radii=draw(hnp.arrays(np.float64, (b, n), elements=st.floats(0, 0.5))),
        max_speeds=draw(hnp.arrays(np.float64, (b, n), elements=st.floats(0, 2))),
        mask=draw(hnp.arrays(np.bool_, (b, n))),
        neighbor_dist=draw(st.floats(0, 10)),
        max_neighbors=draw(st.integers(0, 6)),
        time_horizon=draw(st.floats(0.1, 10)),
        dt=draw(st.floats(0.05, 1)),
    )


@settings(max_examples=300, deadline=None)
@given(crowds())
def test_speed_limit_finite_and_masking(kw):
    out = orca_velocities(**kw)
    assert out.shape == kw["positions"].shape and np.all(np.isfinite(out))
    speed = np.linalg.norm(out, axis=-1)
    # Relative tolerance for float32 round-off. The absolute 1e-18 m/s covers speeds whose float32
    # square underflows (|v| < ~1e-19), which RVO2's own ``absSq(v) > r * r`` test cannot see.
    assert np.all(speed <= kw["max_speeds"].astype(F32) * (1 + 1e-5) + 1e-18)
    mask = kw["mask"]
    assert np.all(out[~mask] == 0)
    # Absent agents must not influence anybody: same answer with them removed.
    for b in range(mask.shape[0]):
        sub = {k: (v[b : b + 1, mask[b]] if isinstance(v, np.ndarray) else v)
               for k, v in kw.items() if k != "mask"}
        np.testing.assert_array_equal(orca_velocities(**sub)[0], out[b, mask[b]])


def test_coincident_agents_are_pushed_apart():
    z = np.zeros((1, 2, 2))
    out = orca_velocities(z, z, z, np.full((1, 2), 0.3), np.ones((1, 2)))
    assert np.all(np.isfinite(out))
    assert out[0, 0, 0] > 0 > out[0, 1, 0]  # lower index goes +x (RVO2 would give NaN)


def test_head_on_by_hand():
    # A at (-1, 0) moving +x meets B at (1, 0) moving -x; radii 0.3, tau 5 s. The relative
    # velocity (2, 0) lies past the cone's right leg; its component along the leg's normal
    # n = (r / d, leg / d) with r = 0.6, d = 2, leg = sqrt(d^2 - r^2) is 2 * 0.3 = 0.6, and each
    # agent takes half: v_A' = v_A - 0.3 * n. Both swerve to their own right.
    pos = np.array([[[-1.0, 0.0], [1.0, 0.0]]])
    vel = np.array([[[1.0, 0.0], [-1.0, 0.0]]])
    out = orca_velocities(pos, vel, vel, np.full((1, 2), 0.3), np.ones((1, 2)))
    expected = np.array([1 - 0.3 * 0.3, -0.3 * np.sqrt(3.64) / 2])
    np.testing.assert_allclose(out[0, 0], expected, atol=1e-6)
    np.testing.assert_allclose(out[0, 1], -expected, atol=1e-6)


def test_lone_agent_gets_clipped_pref_velocity():
    pos = np.array([[[0.0, 0.0], [20.0, 0.0]]])  # the other agent is beyond neighbor_dist
    pref = np.array([[[3.0, 4.0], [0.3, -0.4]]])
    out = orca_velocities(pos, np.zeros_like(pos), pref, np.full((1, 2), 0.3),
                          np.array([[2.0, 2.0]]))
    np.testing.assert_allclose(out[0], [[1.2, 1.6], [0.3, -0.4]], atol=1e-6)


def _good():
    return dict(positions=np.zeros((2, 3, 2)), velocities=np.zeros((2, 3, 2)),
                pref_velocities=np.zeros((2, 3, 2)), radii=np.full((2, 3), 0.3),
                max_speeds=np.ones((2, 3)))


@pytest.mark.parametrize("change, match", [
    (dict(positions=np.zeros((2, 3))), "positions must have shape"),
    (dict(velocities=np.zeros((2, 4, 2))), "velocities must have shape"),
    (dict(radii=np.zeros((3,))), "radii must have shape"),
    (dict(mask=np.ones((2, 3), int)), "mask must be a bool array"),
    (dict(radii=np.full((2, 3), -0.1)), "radii must be >= 0"),
    (dict(max_speeds=np.full((2, 3), -1.0)), "max_speeds must be >= 0"),
    (dict(pref_velocities=np.full((2, 3, 2), np.nan)), "pref_velocities must be finite"),
    (dict(positions=np.full((2, 3, 2), 1e39)), "positions must be finite and within float32"),
    (dict(dt=0.0), "dt must be finite and > 0"),
    (dict(dt=np.inf), "dt must be finite"),
    (dict(time_horizon=-1.0), "time_horizon must be finite and > 0"),
    (dict(neighbor_dist=-0.5), "neighbor_dist must be finite and >= 0"),
    (dict(max_neighbors=-1), "max_neighbors must be an integer >= 0"),
    (dict(max_neighbors=2.5), "max_neighbors must be an integer"),
])
def test_bad_inputs(change, match):
    kw = _good() | change
    with pytest.raises(ValueError, match=match):
        orca_velocities(**kw)


def test_absent_agents_may_hold_garbage():
    kw = _good()
    kw["positions"][0, 2] = np.nan
    kw["radii"][0, 2] = -1.0
    mask = np.ones((2, 3), bool)
    mask[0, 2] = False
    out = orca_velocities(**kw, mask=mask)
    assert np.all(np.isfinite(out)) and np.all(out[0, 2] == 0)


# --- orca_half_planes: the kernel's own lines for one agent ---------------------------------------

def _det(d, w):
    return d[..., 0] * w[..., 1] - d[..., 1] * w[..., 0]


def test_chosen_velocity_satisfies_every_half_plane():
    rng = np.random.default_rng(5)
    n_scenes, kw = 300, dict(neighbor_dist=3.0, max_neighbors=6, time_horizon=4.0, dt=0.25)
    pos, vel, pref, radii, vmax, mask = random_scenes(rng, n_scenes, 12)
    out, used_lp3 = orca._orca_with_flags(pos, vel, pref, radii, vmax, mask=mask, **kw)
    checked = 0
    for c in range(n_scenes):
        n = mask[c].sum()
        for agent in range(n):
            hp = orca.orca_half_planes(pos[c, :n], vel[c, :n], radii[c, :n], agent, **kw)
            nb, points, dirs = hp["neighbors"], hp["points"], hp["directions"]
            assert nb.shape == (len(points),) and points.shape == dirs.shape == (len(nb), 2)
            assert len(nb) <= kw["max_neighbors"] and agent not in nb
            dist = np.linalg.norm(pos[c, nb].astype(F32) - pos[c, agent].astype(F32), axis=1)
            assert np.all(dist < kw["neighbor_dist"]) and np.all(np.diff(dist) >= -1e-6)
            np.testing.assert_allclose(np.linalg.norm(dirs, axis=1), 1.0, atol=1e-6)
            assert np.array_equal(points, points.astype(F32))  # float32-exact values
            if not used_lp3[c, agent]:  # feasible LP: the result is on every permitted side
                assert np.all(_det(dirs, points - out[c, agent]) <= 1e-5)
                checked += len(nb)
    assert checked > 2000


def test_half_planes_head_on_by_hand():
    # The scene of test_head_on_by_hand. w = v_rel - p_rel / tau = (1.6, 0) lies on the cone's
    # axis, so RVO2 takes the right leg: direction (-leg, r) / d with r = 0.6, d = 2,
    # leg = sqrt(d^2 - r^2); u = (v_rel . dir) dir - v_rel and the line passes through v_A + u / 2.
    pos = np.array([[-1.0, 0.0], [1.0, 0.0]])
    vel = np.array([[1.0, 0.0], [-1.0, 0.0]])
    leg = np.sqrt(3.64)
    direction = np.array([-leg / 2, 0.3])
    u = 2 * direction[0] * direction - np.array([2.0, 0.0])
    point = vel[0] + u / 2
    np.testing.assert_allclose(point, [1 - 0.09, -0.3 * leg / 2], atol=1e-12)  # = ORCA's answer
    a = orca.orca_half_planes(pos, vel, np.full(2, 0.3), 0)
    b = orca.orca_half_planes(pos, vel, np.full(2, 0.3), 1)
    np.testing.assert_array_equal(a["neighbors"], [1])
    np.testing.assert_array_equal(b["neighbors"], [0])
    np.testing.assert_allclose(a["directions"], [direction], atol=1e-6)
    np.testing.assert_allclose(a["points"], [point], atol=1e-6)
    np.testing.assert_allclose(b["directions"], [-direction], atol=1e-6)  # mirror image
    np.testing.assert_allclose(b["points"], [-point], atol=1e-6)


def test_half_planes_overlap_and_out_of_range():
    # Overlapping agents (distance 0.4 < 0.6): the line is resolved within one step dt.
    pos = np.array([[0.0, 0.0], [0.4, 0.0], [50.0, 0.0]])
    hp = orca.orca_half_planes(pos, np.zeros((3, 2)), np.full(3, 0.3), 0, dt=0.25)
    np.testing.assert_array_equal(hp["neighbors"], [1])  # agent 2 is beyond neighbor_dist
    # w = -p_rel / dt = (-1.6, 0); u = (r / dt - |w|) w / |w| = (-0.8, 0); direction (0, 1).
    np.testing.assert_allclose(hp["points"], [[-0.4, 0.0]], atol=1e-6)
    np.testing.assert_allclose(hp["directions"], [[0.0, 1.0]], atol=1e-6)
    empty = orca.orca_half_planes(pos, np.zeros((3, 2)), np.full(3, 0.3), 2)
    assert empty["neighbors"].shape == (0,) and empty["points"].shape == (0, 2)


def _good_scene():
    return dict(positions=np.array([[0.0, 0.0], [1.0, 0.0]]), velocities=np.zeros((2, 2)),
                radii=np.full(2, 0.3), agent=0)


@pytest.mark.parametrize("change, match", [
    (dict(positions=np.zeros((1, 2, 2))), r"positions must have shape \(N, 2\)"),
    (dict(velocities=np.zeros((3, 2))), "velocities must have shape"),
    (dict(radii=np.zeros((2, 1))), "radii must have shape"),
    (dict(agent=2), r"agent must be an integer index in \[0, 2\)"),
    (dict(agent=-1), "agent must be an integer index"),
    (dict(agent=0.0), "agent must be an integer index"),
    (dict(agent=True), "agent must be an integer index"),
    (dict(radii=np.array([0.3, -0.1])), "radii must be >= 0"),
    (dict(velocities=np.array([[np.nan, 0.0], [0.0, 0.0]])), "velocities must be finite"),
    (dict(time_horizon=0.0), "time_horizon must be finite and > 0"),
    (dict(dt=-1.0), "dt must be finite and > 0"),
    (dict(max_neighbors=1.5), "max_neighbors must be an integer"),
])
def test_half_planes_bad_inputs(change, match):
    kw = _good_scene() | change
    agent = kw.pop("agent")
    with pytest.raises(ValueError, match=match):
        orca.orca_half_planes(kw.pop("positions"), kw.pop("velocities"), kw.pop("radii"), agent,
                              **kw)
