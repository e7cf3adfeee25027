"""ORCA port vs. the C++ RVO2 library (pyrvo bindings), plus properties and input checks.

Only the tests that take the ``pyrvo`` fixture need the oracle (they are skipped without it); the
rest (hand-built scenes with RVO2's recorded answers, properties, input checks) always run. The
long oracle sweeps are marked ``slow``.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from mibe_lab.sim import orca
from mibe_lab.sim.orca import orca_velocities

F32 = np.float32


@pytest.fixture(scope="module")
def pyrvo():
    return pytest.importorskip(
        "pyrvo", reason="the ORCA oracle is test-only: pip install --no-deps pyrvo==0.4.3 (make test does)"
    )


def rvo_step(pyrvo, pos, vel, pref, radii, vmax, *, dt, nd, mn, th):
    """One RVO2 doStep for one fresh scene: (new velocities float32 (N, 2), neighbour lists)."""
    sim = pyrvo.RVOSimulator()
    sim.set_time_step(float(dt))
    for k in range(len(pos)):
        sim.add_agent(
            tuple(map(float, pos[k])),
            float(nd),
            int(mn),
            float(th),
            float(th),
            float(radii[k]),
            float(vmax[k]),
            tuple(map(float, vel[k])),
        )
        sim.set_agent_pref_velocity(k, tuple(map(float, pref[k])))
    sim.do_step()
    v = np.array([sim.get_agent_velocity(k).to_tuple() for k in range(len(pos))], F32)
    nbs = [
        [sim.get_agent_agent_neighbor(k, q) for q in range(sim.get_agent_num_agent_neighbors(k))]
        for k in range(len(pos))
    ]
    return v.reshape(-1, 2), nbs


def random_scenes(rng, n_scenes, n_max=30, lattice=False):
    """Padded batch of random crowds; small boxes make agents overlap (collision + LP3 cases)."""
    shape = (n_scenes, n_max)
    pos, vel, pref = np.zeros(shape + (2,)), np.zeros(shape + (2,)), np.zeros(shape + (2,))
    radii, vmax, mask = np.zeros(shape), np.zeros(shape), np.zeros(shape, bool)
    for c in range(n_scenes):
        n = rng.integers(2, n_max + 1)
        side = rng.choice([0.5, 1.0, 2.0, 4.0, 8.0])
        if lattice:  # exactly equal distances: exercises the neighbour tie order
            pts = np.stack(np.meshgrid(np.arange(6), np.arange(6)), -1).reshape(-1, 2) * 0.5
            pos[c, :n] = pts[rng.choice(len(pts), n, replace=False)]
        else:
            pos[c, :n] = rng.uniform(-side / 2, side / 2, (n, 2))
        radii[c, :n] = rng.uniform(0.1, 0.5, n)
        vmax[c, :n] = rng.uniform(0.5, 2.0, n)
        vel[c, :n] = rng.uniform(-1, 1, (n, 2)) * vmax[c, :n, None]
        pref[c, :n] = rng.uniform(-2, 2, (n, 2))
        mask[c, :n] = True
    return pos, vel, pref, radii, vmax, mask


def crowded_scene(rng, n_range=(1, 30), lattice_share=1 / 3):
    """One scene of the crowded, overlapping kind: float32 arrays and the ORCA parameters.

    1-30 agents in a square of 0.7-8 m (``lattice_share`` of the scenes on a lattice: exact
    distance ties), radii 0.25-0.45 m, max speeds 0.6-1.4 m/s, current velocities up to twice the
    max speed, max_neighbors 4, 10, 24 or below N.
    """
    n = int(rng.integers(n_range[0], n_range[1] + 1))
    if rng.random() < lattice_share:
        g = int(np.ceil(np.sqrt(n))) + int(rng.integers(0, 3))
        spacing = float(rng.choice([0.25, 0.5, 0.6, 1.0]))
        pts = np.stack(np.meshgrid(np.arange(g), np.arange(g)), -1).reshape(-1, 2) * spacing
        pos = pts[rng.choice(len(pts), n, replace=False)] - spacing * (g - 1) / 2
        radii = np.full(n, 0.3) if rng.random() < 0.5 else rng.uniform(0.25, 0.45, n)
    else:
        side = rng.uniform(0.7, 8.0)
        pos = rng.uniform(-side / 2, side / 2, (n, 2))
        radii = rng.uniform(0.25, 0.45, n)
    vmax = rng.uniform(0.6, 1.4, n)
    vel = rng.uniform(-1, 1, (n, 2)) * vmax[:, None] * rng.uniform(0.5, 2.0)
    pref = rng.uniform(-1.5, 1.5, (n, 2))
    mn = int(rng.choice([4, 10, 24, int(rng.integers(0, n))]))
    params = dict(
        dt=float(rng.choice([0.1, 0.25, 0.5])),
        nd=float(rng.choice([1.5, 3.0, 10.0])),
        mn=mn,
        th=float(rng.choice([1.0, 2.0, 5.0])),
    )
    return [a.astype(F32) for a in (pos, vel, pref, radii, vmax)], params


def coverage(pos, radii, vel, vmax, nbs, cap, range_sq):
    """What a scene exercises: overlapping neighbour pairs, over-speed agents, agents whose
    neighbour list is cut inside an exact distance tie (all, and in crowds over 10 agents, where
    RVO2's kd-tree has several leaves)."""
    overlap = sum(
        bool(np.sum((pos[j] - pos[i]) ** 2) <= (radii[i] + radii[j]) ** 2)
        for i, nb in enumerate(nbs)
        for j in nb
    )
    over_speed = int(np.sum(np.sum(vel * vel, 1) > vmax * vmax))
    ties = 0
    for i in range(len(pos)):
        d = pos[i] - np.delete(pos, i, 0)
        d2 = np.sort(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1])  # float32, as RVO2 computes them
        ties += bool(0 < cap < len(d2) and d2[cap - 1] == d2[cap] < range_sq)
    return np.array([overlap, over_speed, ties, ties if len(pos) > 10 else 0])


def check_against_rvo2(pyrvo, rng, n_scenes, n_range=(1, 30), lattice_share=1 / 3):
    """Our kernel on scene after scene vs. RVO2: the worst |difference| and coverage counts.

    Counts: overlapping neighbour pairs, over-speed agents, tie cuts, tie cuts among > 10 agents,
    agents in linearProgram3, agents RVO2 sends faster than their max speed.
    """
    worst, counts = 0.0, np.zeros(6, int)
    for _ in range(n_scenes):
        (pos, vel, pref, radii, vmax), p = crowded_scene(rng, n_range, lattice_share)
        out, lp3 = orca._orca_with_flags(
            pos[None],
            vel[None],
            pref[None],
            radii[None],
            vmax[None],
            neighbor_dist=p["nd"],
            max_neighbors=p["mn"],
            time_horizon=p["th"],
            dt=p["dt"],
        )
        ref, nbs = rvo_step(pyrvo, pos, vel, pref, radii, vmax, **p)
        assert np.isfinite(ref).all()
        worst = max(worst, float(np.abs(ref - out[0]).max(initial=0.0)))
        cap = min(p["mn"], len(pos) - 1)
        counts[:4] += coverage(pos, radii, vel, vmax, nbs, cap, F32(p["nd"]) * F32(p["nd"]))
        counts[4] += lp3.sum()
        counts[5] += np.sum(np.sum(ref * ref, 1) > vmax * vmax * F32(1.00001))
    return worst, counts


@pytest.mark.parametrize("seed", range(3))
def test_crowded_overlapping_scenes_match_rvo2(pyrvo, seed):
    """The issue's kind of scene: overlaps, over-speed agents, ties with max_neighbors < N."""
    worst, counts = check_against_rvo2(pyrvo, np.random.default_rng(seed), 120)
    assert worst <= 1e-5
    # overlaps, over-speed, tie cuts (> 10 agents too), LP3, RVO2 above max speed: all covered
    assert np.all(counts >= [2000, 300, 40, 30, 500, 10])


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(10, 20))
def test_crowded_overlapping_scenes_match_rvo2_long(pyrvo, seed):
    worst, counts = check_against_rvo2(pyrvo, np.random.default_rng(seed), 400)
    assert worst <= 1e-5
    assert np.all(counts >= [8000, 1500, 250, 200, 2500, 40])


@pytest.mark.slow
@pytest.mark.parametrize("n_range", [(1, 10), (11, 30)])
def test_lattice_ties_match_rvo2_long(pyrvo, n_range):
    """Ties decided by RVO2's kd-tree visiting order (a single leaf up to 10 agents)."""
    worst, counts = check_against_rvo2(
        pyrvo, np.random.default_rng(sum(n_range)), 1500, n_range, lattice_share=1.0
    )
    assert worst <= 1e-5 and counts[2] >= 500 and (n_range[0] <= 10 or counts[3] >= 3000)


def f32s(lo, hi):
    """Float32 values in [lo, hi] (the bounds rounded to float32)."""
    return st.floats(float(F32(lo)), float(F32(hi)), width=32)


SIDES = (0.7, 1.5, 3.0, 8.0)
RADII = tuple(float(F32(r)) for r in (0.25, 0.3, 0.45))


def grid_points(side):
    """The coarse grid of a box, rounded to float32 as the arrays store it (0.7 * 0.5 is not one)."""
    return [float(F32(x * side)) for x in (-0.5, -0.25, 0.0, 0.25, 0.5)]


def test_sampled_constants_are_float32_values():
    """Hypothesis refuses an array element that float32 would change (-0.35, 0.3) since 6.175."""
    for value in [v for side in SIDES for v in grid_points(side)] + list(RADII):
        assert float(F32(value)) == value


@st.composite
def oracle_scenes(draw):
    """1-30 agents, coordinates on a coarse grid (ties, coincident agents) or free in a box."""
    n = draw(st.integers(1, 30))
    side = draw(st.sampled_from(SIDES))
    grid = st.sampled_from(grid_points(side))
    coord = st.one_of(grid, f32s(-side / 2, side / 2))
    vmax = draw(hnp.arrays(F32, n, elements=f32s(0.6, 1.4)))
    speed = f32s(-2.8, 2.8)  # up to twice the largest max speed
    return dict(
        pos=draw(hnp.arrays(F32, (n, 2), elements=coord)),
        vel=draw(hnp.arrays(F32, (n, 2), elements=st.one_of(st.just(0.0), speed))),
        pref=draw(hnp.arrays(F32, (n, 2), elements=f32s(-1.5, 1.5))),
        radii=draw(hnp.arrays(F32, n, elements=st.sampled_from(RADII) | f32s(0.25, 0.45))),
        vmax=vmax,
        params=dict(
            dt=draw(st.sampled_from([0.1, 0.25, 0.5])),
            nd=draw(st.sampled_from([1.5, 3.0, 10.0])),
            mn=draw(st.sampled_from([0, 1, 2, 4, 10, 24]) | st.integers(0, n)),
            th=draw(st.sampled_from([1.0, 2.0, 5.0])),
        ),
    )


@settings(max_examples=60, deadline=None)
@given(oracle_scenes())
def test_hypothesis_scenes_match_rvo2(pyrvo, scene):
    p = scene["params"]
    args = [scene[k] for k in ("pos", "vel", "pref", "radii", "vmax")]
    ref, _ = rvo_step(pyrvo, *args, **p)
    out = orca_velocities(
        *(a[None] for a in args),
        neighbor_dist=p["nd"],
        max_neighbors=p["mn"],
        time_horizon=p["th"],
        dt=p["dt"],
    )[0]
    assert np.isfinite(out).all()
    # RVO2 returns NaN only where a pair's cutoff vector w is nonzero but |w|**2 underflows (e.g.
    # agents 1e-32 m apart, standing): the one deviation, documented in orca; not this test's case.
    assume(np.isfinite(ref).all())
    assert np.abs(ref - out).max(initial=0.0) <= 1e-5


@pytest.mark.parametrize(
    "seed, dt, nd, mn, th, lattice, n_max",
    [
        (0, 0.25, 10.0, 10, 5.0, False, 30),
        (1, 0.1, 3.0, 4, 2.0, False, 30),  # neighbour list truncated by count and by range
        (2, 0.5, 1.5, 3, 1.0, False, 30),
        (3, 0.25, 10.0, 3, 5.0, True, 10),  # ties in a single kd-tree leaf
        (4, 0.25, 10.0, 5, 5.0, True, 30),  # ties across kd-tree leaves
    ],
)
def test_matches_rvo2(pyrvo, seed, dt, nd, mn, th, lattice, n_max):
    rng = np.random.default_rng(seed)
    n_scenes = 250
    pos, vel, pref, radii, vmax, mask = random_scenes(rng, n_scenes, n_max, lattice)
    out, used_lp3 = orca._orca_with_flags(
        pos, vel, pref, radii, vmax, neighbor_dist=nd, max_neighbors=mn, time_horizon=th, dt=dt, mask=mask
    )
    assert np.all(out[~mask] == 0)
    worst = 0.0
    for c in range(n_scenes):
        n = mask[c].sum()
        args = [a[c, :n].astype(F32) for a in (pos, vel, pref, radii, vmax)]
        ref, _ = rvo_step(pyrvo, *args, dt=dt, nd=nd, mn=mn, th=th)
        assert np.all(np.isfinite(ref))
        worst = max(worst, float(np.abs(ref - out[c, :n]).max()))
    assert worst <= 1e-5
    assert used_lp3.sum() >= 150 and used_lp3.any(axis=1).sum() >= 30  # LP3 well covered


# --- hand-built scenes, with the answers RVO2 2.0.3 gives ----------------------------------------

# Four agents, all faster than their max speed; 0, 1 and 3 overlap one another (0.25-0.45 m apart,
# radii 0.34-0.44 m). Agent 3's linear program is infeasible and linearProgram3 projects nearly
# parallel lines onto each other: RVO2 answers ~8 m/s for a max speed of 0.9 m/s. (The port used
# to rescale this onto the max-speed circle: off by 5.4 m/s.)
OVERSPEED = dict(
    pos=[[-0.33, -0.09], [-0.58, -0.24], [0.33, 0.53], [-0.37, 0.16]],
    vel=[[1.0, -0.5], [1.1, -0.2], [1.1, -0.3], [1.2, -0.5]],
    pref=[[0.5, -0.8], [-0.8, 0.8], [1.3, 0.4], [0.1, -1.2]],
    radii=[0.44, 0.39, 0.37, 0.34],
    vmax=[1.1, 0.7, 1.1, 0.9],
    params=dict(dt=0.25, nd=10.0, mn=10, th=5.0),
    expected=[
        [1.0177015, -0.41747332],
        [-0.65192664, 0.25493395],
        [1.0513569, 0.32349446],
        [-6.0976562, 5.2158203],
    ],
)

# 11 agents on the unit grid {0..3} x {0..2} without (0, 0), all standing, all wanting +x, two
# neighbours each. Agent 5 at (2, 1) has four neighbours at distance 1; RVO2's kd-tree (split at
# x = 1.5, partition swaps) meets agent 6, right in front, before agents 1 and 4, so agent 5 keeps
# [6, 1] and nearly stops. Index order would keep [1, 4]: full speed, off by 0.96 m/s.
GRID = np.array([[x, y] for y in range(3) for x in range(4)][1:], float)
TIES = dict(
    pos=GRID.tolist(),
    vel=np.zeros((11, 2)).tolist(),
    pref=[[1.0, 0.0]] * 11,
    radii=[0.3] * 11,
    vmax=[1.0] * 11,
    params=dict(dt=0.25, nd=10.0, mn=2, th=5.0),
    expected=[
        [0.04, 0.0],
        [0.04, 0.0],
        [1.0, 0.0],
        [0.04, 0.0],
        [1.0, 0.0],
        [0.04, 0.0],
        [1.0, 0.0],
        [0.04, 0.0],
        [1.0, 0.0],
        [0.04, 0.0],
        [1.0, 0.0],
    ],
)
TIES_NEIGHBORS = {4: [0, 8], 5: [6, 1], 9: [5, 10]}


def _hand_built(scene):
    p = scene["params"]
    args = [np.array(scene[k], F32) for k in ("pos", "vel", "pref", "radii", "vmax")]
    kw = dict(neighbor_dist=p["nd"], max_neighbors=p["mn"], time_horizon=p["th"], dt=p["dt"])
    return args, kw


def test_overlapping_overspeed_scene_by_hand():
    (pos, vel, pref, radii, vmax), kw = _hand_built(OVERSPEED)
    assert np.all(np.sum(vel * vel, 1) > vmax * vmax)
    out, lp3 = orca._orca_with_flags(pos[None], vel[None], pref[None], radii[None], vmax[None], **kw)
    np.testing.assert_allclose(out[0], np.array(OVERSPEED["expected"], F32), rtol=0, atol=1e-5)
    assert lp3[0, 3] and np.hypot(*out[0, 3]) > 8 * vmax[3]  # RVO2's own overshoot, kept
    for agent in (0, 1, 3):  # these overlap one another: RVO2's collision branch
        others = [j for j in (0, 1, 3) if j != agent]
        assert np.all(np.linalg.norm(pos[others] - pos[agent], axis=1) < radii[others] + radii[agent])


def test_neighbor_ties_follow_rvo2_kd_tree():
    (pos, vel, pref, radii, vmax), kw = _hand_built(TIES)
    for agent, neighbors in TIES_NEIGHBORS.items():
        np.testing.assert_array_equal(
            orca.orca_half_planes(pos, vel, radii, agent, **kw)["neighbors"], neighbors
        )
    out = orca_velocities(pos[None], vel[None], pref[None], radii[None], vmax[None], **kw)[0]
    np.testing.assert_allclose(out, np.array(TIES["expected"], F32), rtol=0, atol=1e-5)
    # Padding does not move the tree: absent agents (garbage included) are left out of it.
    pad = [
        np.concatenate([a, np.full((2,) + a.shape[1:], np.nan, F32)]) for a in (pos, vel, pref, radii, vmax)
    ]
    mask = np.arange(13) < 11
    padded = orca_velocities(*(a[None] for a in pad), mask=mask[None], **kw)[0]
    np.testing.assert_array_equal(padded[:11], out)


COINCIDENT = dict(  # test_coincident_agents_with_equal_velocities_ignore_each_other
    pos=[[0.0, 0.0], [0.0, 0.0], [0.2, 0.1]],
    vel=[[0.0, 0.0]] * 3,
    pref=[[0.0, 0.0]] * 3,
    radii=[0.3] * 3,
    vmax=[1.0] * 3,
    params=dict(dt=0.25, nd=10.0, mn=10, th=5.0),
    expected=[[-0.67331254, -0.33665627], [-0.67331254, -0.33665627], [0.67331254, 0.33665627]],
)


@pytest.mark.parametrize("scene", [OVERSPEED, TIES, COINCIDENT], ids=["overspeed", "ties", "coincident"])
def test_hand_built_scenes_are_rvo2s_answers(pyrvo, scene):
    args, kw = _hand_built(scene)
    ref, nbs = rvo_step(pyrvo, *args, **scene["params"])
    np.testing.assert_allclose(ref, np.array(scene["expected"], F32), rtol=0, atol=1e-6)
    out = orca_velocities(*(a[None] for a in args), **kw)[0]
    np.testing.assert_array_equal(out, ref)
    if scene is TIES:
        assert all(nbs[a] == nb for a, nb in TIES_NEIGHBORS.items())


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
        if all(
            np.linalg.norm(p - q) >= 0.62 and np.linalg.norm(g - h) >= 0.62
            for q, h in zip(starts, goals, strict=True)
        ):
            starts.append(p)
            goals.append(g)
    return np.array(starts, F32), np.array(goals)


def pref_towards(pos, goals):
    d = goals - pos.astype(np.float64)
    norm = np.linalg.norm(d, axis=-1, keepdims=True)
    return (d / np.maximum(norm, 1.0)).astype(F32)  # vector to goal, capped at unit length


def test_trajectories_match_rvo2(pyrvo):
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
        vel = orca_velocities(
            pos,
            vel,
            pref,
            radii,
            vmax,
            neighbor_dist=10.0,
            max_neighbors=10,
            time_horizon=5.0,
            dt=0.25,
            mask=mask,
        ).astype(F32)
        pos = (pos + vel * dt).astype(F32)  # RVO2's Agent::update, in float32
        for b, sim in enumerate(sims):
            for k in range(mask[b].sum()):
                sim.set_agent_pref_velocity(k, tuple(map(float, pref[b, k])))
            sim.do_step()
            ref = np.array([sim.get_agent_position(k).to_tuple() for k in range(mask[b].sum())])
            worst = max(worst, float(np.abs(ref - pos[b, : mask[b].sum()]).max()))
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
    out, lp3 = orca._orca_with_flags(**kw)
    assert out.shape == kw["positions"].shape and np.all(np.isfinite(out))
    mask = kw["mask"]
    assert np.all(out[~mask] == 0)
    # Absent agents must not influence anybody: same answer with them removed.
    lines = {k: kw[k] for k in ("neighbor_dist", "max_neighbors", "time_horizon", "dt")}
    speed = np.linalg.norm(out, axis=-1)
    vmax = kw["max_speeds"].astype(F32).astype(float)
    for b in range(mask.shape[0]):
        sub = {
            k: (v[b : b + 1, mask[b]] if isinstance(v, np.ndarray) else v)
            for k, v in kw.items()
            if k != "mask"
        }
        np.testing.assert_array_equal(orca_velocities(**sub)[0], out[b, mask[b]])
        # A feasible LP stays in the max-speed disc up to float32 round-off, which grows with the
        # lines' distance |p| from the origin (RVO2's linearProgram1 discriminant: about
        # sqrt(eps) |p|). The infeasible branch (LP3) may leave the disc, as RVO2's does.
        for k, agent in enumerate(np.flatnonzero(mask[b])):
            if lp3[b, agent]:
                continue
            hp = orca.orca_half_planes(sub["positions"][0], sub["velocities"][0], sub["radii"][0], k, **lines)
            far = np.linalg.norm(hp["points"], axis=1).max(initial=0.0)
            assert speed[b, agent] <= vmax[b, agent] * (1 + 1e-5) + 1e-3 * (1e-3 + far)


@settings(max_examples=100, deadline=None)
@given(crowds())
def test_unchecked_entry_is_the_checked_one(kw):
    np.testing.assert_array_equal(orca.orca_velocities_unchecked(**kw), orca_velocities(**kw))
    # Any float dtype and memory layout: it converts like the checked entry does.
    views = {
        k: (np.asfortranarray(v) if isinstance(v, np.ndarray) and k != "mask" else v) for k, v in kw.items()
    }
    np.testing.assert_array_equal(orca.orca_velocities_unchecked(**views), orca_velocities(**kw))


@pytest.mark.parametrize("seed", range(40))
def test_a_prefix_of_the_agents_gets_what_the_full_call_gives_it(seed):
    """The ORCA robot (agent 0) is computed alone; its velocity is the full call's, bit for bit."""
    rng = np.random.default_rng(seed)
    b, n = 6, int(rng.integers(1, 12))
    pos = rng.uniform(-2, 2, (b, n, 2))
    pos[:, -1] = pos[:, 0] + rng.choice([0.0, 0.4], size=(b, 1))  # overlaps and coincident agents
    vel, pref = rng.uniform(-1.5, 1.5, (b, n, 2)), rng.uniform(-1, 1, (b, n, 2))
    radii, speeds = rng.uniform(0.2, 0.5, (b, n)), rng.uniform(0.5, 1.4, (b, n))
    mask = rng.random((b, n)) < 0.8
    kw = dict(max_neighbors=int(rng.integers(1, 6)), mask=mask)
    full = orca.orca_velocities_unchecked(pos, vel, pref, radii, speeds, **kw)
    for k in (1, 2, n):
        part = orca.orca_velocities_unchecked(pos, vel, pref, radii, speeds, agents=k, **kw)
        np.testing.assert_array_equal(part[:, :k], full[:, :k])
        assert np.all(part[:, k:] == 0)


def test_unchecked_entry_defaults_and_padding():
    rng = np.random.default_rng(11)
    pos, vel, pref, radii, vmax, mask = random_scenes(rng, 20, 12)
    for m in (None, mask):
        np.testing.assert_array_equal(
            orca.orca_velocities_unchecked(pos, vel, pref, radii, vmax, mask=m),
            orca_velocities(pos, vel, pref, radii, vmax, mask=m),
        )
        np.testing.assert_array_equal(
            orca.orca_velocities_unchecked(
                pos,
                vel,
                pref,
                radii,
                vmax,
                neighbor_dist=2.0,
                max_neighbors=3,
                time_horizon=1.5,
                dt=0.1,
                mask=m,
            ),
            orca_velocities(
                pos,
                vel,
                pref,
                radii,
                vmax,
                neighbor_dist=2.0,
                max_neighbors=3,
                time_horizon=1.5,
                dt=0.1,
                mask=m,
            ),
        )


def test_coincident_agents_with_equal_velocities_ignore_each_other():
    # Agents 0 and 1 coincide and stand still: w = v_rel - p_rel / dt is exactly zero and RVO2's
    # line, w / |w|, is NaN, which none of its tests act on. So each sees only agent 2 at
    # p = (0.2, 0.1), overlapping (0.22 < 0.6): w = -p / dt, u = (0.6 / dt - |w|) w / |w| and the
    # answer is u / 2 (the pref velocity 0 projected onto the line); agent 2 gets the opposite.
    pos = np.array([[[0.0, 0.0], [0.0, 0.0], [0.2, 0.1]]])
    z = np.zeros((1, 3, 2))
    out = orca_velocities(pos, z, z, np.full((1, 3), 0.3), np.ones((1, 3)))
    w = -np.array([0.2, 0.1]) / 0.25
    u = (0.6 / 0.25 - np.linalg.norm(w)) * w / np.linalg.norm(w)
    np.testing.assert_allclose(out[0], [u / 2, u / 2, -u / 2], atol=1e-6)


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
    out = orca_velocities(pos, np.zeros_like(pos), pref, np.full((1, 2), 0.3), np.array([[2.0, 2.0]]))
    np.testing.assert_allclose(out[0], [[1.2, 1.6], [0.3, -0.4]], atol=1e-6)


def _good():
    return dict(
        positions=np.zeros((2, 3, 2)),
        velocities=np.zeros((2, 3, 2)),
        pref_velocities=np.zeros((2, 3, 2)),
        radii=np.full((2, 3), 0.3),
        max_speeds=np.ones((2, 3)),
    )


@pytest.mark.parametrize(
    "change, match",
    [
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
        (dict(max_neighbors=True), r"max_neighbors must be an integer >= 0; got True"),
        (dict(dt="soon"), r"dt must be finite and > 0 \(in float32\); got 'soon'"),
        # The message names the offending value and where it is.
        (
            dict(radii=np.array([[0.3, 0.3, 0.3], [0.3, -0.1, 0.3]])),
            r"radii must be >= 0 for present agents; got -0.1 at index \(1, 1\)",
        ),
        (
            dict(velocities=np.pad(np.full((1, 1, 1), np.inf), ((1, 0), (2, 0), (0, 1)))),
            r"velocities must be finite and within float32 range for present agents; got inf at index "
            r"\(1, 2, 0\)",
        ),
    ],
)
def test_bad_inputs(change, match):
    kw = _good() | change
    with pytest.raises(ValueError, match=match):
        orca_velocities(**kw)


def test_bad_value_of_an_absent_agent_is_not_reported():
    kw = _good()
    kw["radii"][0, 0] = -5.0  # absent: ignored
    kw["radii"][1, 2] = -0.2  # present: reported
    mask = np.ones((2, 3), bool)
    mask[0, 0] = False
    with pytest.raises(ValueError, match=r"got -0.2 at index \(1, 2\)"):
        orca_velocities(**kw, mask=mask)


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
    return dict(
        positions=np.array([[0.0, 0.0], [1.0, 0.0]]),
        velocities=np.zeros((2, 2)),
        radii=np.full(2, 0.3),
        agent=0,
    )


@pytest.mark.parametrize(
    "change, match",
    [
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
    ],
)
def test_half_planes_bad_inputs(change, match):
    kw = _good_scene() | change
    agent = kw.pop("agent")
    with pytest.raises(ValueError, match=match):
        orca.orca_half_planes(kw.pop("positions"), kw.pop("velocities"), kw.pop("radii"), agent, **kw)
