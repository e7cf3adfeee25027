"""The compiled reward kernels must give the numbers of the readable NumPy functions.

Exactly, except eq. 17's trigonometry where NumPy's ``arctan2`` is not the C library's (AVX-512
SIMD): there within ``TRIG_ATOL`` (``fused_reward``'s docstring)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mibe_lab.config import DENSE, GENERAL_DENSE, RewardConfig
from mibe_lab.inductive_bias import apf, fused_reward, rewards
from mibe_lab.sim.crowd import CrowdSim
from mibe_lab.sim.events import step_events

KINDS = ("mibe", "mibe_position", "crowdnav", "sg_dqn")
_PROBE = np.random.default_rng(0).normal(size=(2, 20000))
NUMPY_ATAN2_IS_LIBM = bool((np.arctan2(*_PROBE) == np.array([math.atan2(y, x) for y, x in _PROBE.T])).all())
"""Whether this CPU's NumPy runs the C library's float64 ``arctan2`` (every CPU without AVX-512)."""
TRIG_ATOL = 1e-15
"""A few units in the last place of a penalty of at most ``zeta`` (<= 1)."""


def assert_term(fast, slow, term):
    """Bit-identical, or within ``TRIG_ATOL`` for the terms eq. 17's angles enter, where NumPy's
    ``arctan2`` is a SIMD routine."""
    if term in ("direction", "total") and not NUMPY_ATAN2_IS_LIBM:
        np.testing.assert_allclose(fast, slow, rtol=0, atol=TRIG_ATOL, err_msg=term)
    else:
        np.testing.assert_array_equal(fast, slow, err_msg=term)


def reference(monkeypatch):
    """Switch both modules to their NumPy reference path."""
    monkeypatch.setattr(apf, "compiled", lambda *arrays: False)
    monkeypatch.setattr(rewards, "compiled", lambda *arrays: False)


def random_step(rng, batch, humans, spread):
    """States before and after a step with close, overlapping and coincident agents."""
    robot = np.zeros((batch, 9))
    robot[:, 0:2] = rng.uniform(-spread, spread, (batch, 2))
    robot[:, 4] = rng.uniform(0.1, 0.5, batch)
    robot[:, 5:7] = rng.uniform(-spread, spread, (batch, 2))
    robot[:, 7] = 1.0
    robot[:, 8] = rng.uniform(-np.pi, np.pi, batch)
    people = np.zeros((batch, humans, 5))
    people[..., 0:2] = robot[:, None, 0:2] + rng.normal(0, spread / 2, (batch, humans, 2))
    people[..., 2:4] = rng.uniform(-1, 1, (batch, humans, 2))
    people[..., 4] = rng.uniform(0.1, 0.5, (batch, humans))
    if humans:
        people[0, 0, 0:2] = robot[0, 0:2]  # coincident centres: no direction, no force
    velocity = rng.uniform(-1, 1, (batch, 2))
    velocity[rng.random(batch) < 0.2] = 0.0  # standing still: theta_0 is the heading
    next_robot = robot.copy()
    next_robot[:, 2:4] = velocity
    next_robot[:, 0:2] += 0.25 * velocity
    if batch > 1:
        next_robot[1, 0:2] = robot[1, 5:7]  # an arrival
    next_humans = people.copy()
    next_humans[..., 0:2] += 0.25 * people[..., 2:4]
    mask = rng.random((batch, humans)) < 0.8
    timed_out = rng.random(batch) < 0.3
    events = step_events(robot, people, next_robot, next_humans, mask=mask, timed_out=timed_out)
    return robot, people, next_robot, next_humans, events


def both(monkeypatch, config, *step, mask=None):
    fast = rewards.reward_terms(config, *step, 0.25, mask=mask, validate=False)
    with monkeypatch.context() as patch:
        reference(patch)
        slow = rewards.reward_terms(config, *step, 0.25, mask=mask, validate=False)
    return fast, slow


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("apf_distance", ["surface", "centre"])
@pytest.mark.parametrize("collision_terms", ["tau_only", "literal"])
@pytest.mark.parametrize("humans", [0, 1, 5, 8, 10, 13, 20])
def test_terms_are_bit_identical_to_the_reference(monkeypatch, kind, apf_distance, collision_terms, humans):
    config = RewardConfig(kind=kind, apf_distance=apf_distance, collision_terms=collision_terms)
    rng = np.random.default_rng(humans)
    for trial in range(20):
        step = random_step(rng, batch=7, humans=humans, spread=[0.5, 2.0, 6.0][trial % 3])
        fast, slow = both(monkeypatch, config, *step)
        for term in rewards.TERMS:
            assert_term(fast[term], slow[term], term)
            assert fast[term].dtype == np.float64


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    batch=st.integers(1, 4),
    humans=st.integers(0, 30),
    spread=st.floats(0.05, 20.0),
    kind=st.sampled_from(KINDS),
)
def test_any_scene_is_bit_identical(seed, batch, humans, spread, kind):
    rng = np.random.default_rng(seed)
    step = random_step(rng, batch, humans, spread)
    config = RewardConfig(kind=kind)
    fast = rewards.reward_terms(config, *step, 0.25, validate=False)
    slow = {}
    original = (apf.compiled, rewards.compiled)
    try:
        apf.compiled = rewards.compiled = lambda *arrays: False
        slow = rewards.reward_terms(config, *step, 0.25, validate=False)
    finally:
        apf.compiled, rewards.compiled = original
    for term in rewards.TERMS:
        assert_term(fast[term], slow[term], term)


def test_explicit_mask_and_resultant_force_match(monkeypatch):
    rng = np.random.default_rng(3)
    robot, people, next_robot, next_humans, events = random_step(rng, 9, 10, 2.0)
    mask = rng.random((9, 10)) < 0.5
    fast, slow = both(monkeypatch, RewardConfig(), robot, people, next_robot, next_humans, events, mask=mask)
    assert_term(fast["direction"], slow["direction"], "direction")
    config = RewardConfig()
    force = fused_reward.resultant_force(
        robot, people, mask, config.phi, config.d_huma, config.delta, False, apf._TINY, apf.CONTACT_EPS
    )
    expected = apf.resultant_force(robot, people, phi=config.phi, d_huma=config.d_huma, mask=mask)
    np.testing.assert_array_equal(force, expected)


@pytest.mark.parametrize("env_config", [GENERAL_DENSE, DENSE])
def test_simulated_episodes_are_bit_identical(monkeypatch, env_config):
    """The simulator's own events (finished rows included) give the same rewards on both paths."""
    rng = np.random.default_rng(1)
    sim = CrowdSim(env_config, 16)
    sim.reset(np.arange(16))
    for _ in range(60):
        robot, people = sim.robot, sim.humans
        events = sim.step(rng.uniform(-1, 1, (16, 2)))
        step = (robot, people, sim.robot, sim.humans, events)
        live = ~sim.done | events.done
        for kind in KINDS:
            fast, slow = both(monkeypatch, RewardConfig(kind=kind), *step)
            assert_term(fast["total"][live], slow["total"][live], "total")


def test_torch_and_float32_keep_the_reference_path():
    assert apf.compiled(np.zeros((1, 9)), np.zeros((1, 2, 5)))
    assert not apf.compiled(np.zeros((1, 9), np.float32))
    torch = pytest.importorskip("torch")
    assert not apf.compiled(torch.zeros(1, 9, dtype=torch.float64))


def assert_same_bits(a, b, name=""):
    """Equal as float64 bit patterns: -0.0 differs from 0.0 (``assert_array_equal`` says equal)."""
    a, b = np.ascontiguousarray(a, dtype=np.float64), np.ascontiguousarray(b, dtype=np.float64)
    np.testing.assert_array_equal(a.view(np.int64), b.view(np.int64), err_msg=name)


def test_a_force_of_negative_zeros_sums_to_positive_zero(monkeypatch):
    """Regression: the running sum started from the first human's term, so a sum of -0.0 terms
    stayed -0.0 where NumPy's gives 0.0, and atan2 turned the force's direction from pi to -pi."""
    robot = np.array([[0.0, 0.0, 0.0, 0.0, 0.3, -3.0, -0.0, 1.0, 0.0]])
    people = np.array([[[5.0, 9.0, 0.0, 0.0, 0.3]]])  # out of range: a zero force, -0.0 in y
    mask = np.ones((1, 1), dtype=bool)
    config = RewardConfig()
    force = fused_reward.resultant_force(
        robot, people, mask, config.phi, config.d_huma, config.delta, False, apf._TINY, apf.CONTACT_EPS
    )
    assert_same_bits(force, apf.resultant_force(robot, people, mask=mask))
    for theta in np.linspace(-np.pi, np.pi, 61):
        moved = robot.copy()
        moved[0, 8] = theta  # standing still: theta_0 is the heading
        fast, slow = both(
            monkeypatch, config, robot, people, moved, people, step_events(robot, people, moved, people)
        )
        if NUMPY_ATAN2_IS_LIBM:
            assert_same_bits(fast["direction"], slow["direction"], f"theta={theta}")
        else:
            assert_term(fast["direction"], slow["direction"], "direction")


@pytest.mark.parametrize("humans", [7, 8, 127, 128, 129, 200, 256, 300])
def test_safety_sums_of_any_crowd_size_are_bit_identical(monkeypatch, humans):
    """NumPy sums more than 128 humans in halves; the kernel does the same."""
    rng = np.random.default_rng(humans)
    step = random_step(rng, batch=20, humans=humans, spread=1.0)
    for kind in ("mibe", "sg_dqn"):
        fast, slow = both(monkeypatch, RewardConfig(kind=kind), *step)
        for term in rewards.TERMS:
            if NUMPY_ATAN2_IS_LIBM or term not in ("direction", "total"):
                assert_same_bits(fast[term], slow[term], f"{kind} {term}")
            else:
                assert_term(fast[term], slow[term], term)
