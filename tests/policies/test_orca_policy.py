"""The ORCA robot: its compiled decision against the checked ORCA reference, and its input errors."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mibe_lab.config import scenario_config
from mibe_lab.policies.orca import OrcaPolicy
from mibe_lab.sim.crowd import CrowdSim, preferred_velocity
from mibe_lab.sim.orca import orca_velocities

CONFIG = scenario_config("general_dense")


def reference(policy: OrcaPolicy, robot: np.ndarray, humans: np.ndarray, mask=None) -> np.ndarray:
    """Agent 0 of the checked ``orca_velocities`` on the robot-first scene the policy builds."""
    c = policy.config
    pad = c.orca_radius_padding + policy.safety_space
    pref = np.zeros((len(robot), humans.shape[1] + 1, 2))
    pref[:, 0] = preferred_velocity(robot[:, :2], robot[:, 5:7], c.v_pref)
    new = orca_velocities(
        np.concatenate([robot[:, None, :2], humans[..., :2]], 1),
        np.concatenate([robot[:, None, 2:4], humans[..., 2:4]], 1),
        pref,
        np.concatenate([robot[:, None, 4], humans[..., 4]], 1) + pad,
        np.concatenate([robot[:, None, 7], np.full(humans.shape[:2], c.v_pref)], 1),
        neighbor_dist=c.orca_neighbor_dist,
        max_neighbors=c.orca_max_neighbors,
        time_horizon=c.orca_time_horizon,
        dt=c.time_step,
        mask=None if mask is None else np.concatenate([np.ones((len(robot), 1), bool), mask], 1),
    )
    return new[:, 0]


coordinate = st.floats(-6, 6, allow_nan=False)
speed = st.floats(-1.2, 1.2, allow_nan=False)


@settings(max_examples=80, deadline=None)
@given(
    st.lists(st.tuples(coordinate, coordinate, speed, speed), min_size=0, max_size=12),
    st.tuples(coordinate, coordinate, speed, speed, coordinate, coordinate),
    st.sampled_from([0.0, 0.15]),
)
def test_the_decision_is_bit_identical_to_the_checked_orca(people, me, safety_space):
    robot = np.array([[me[0], me[1], me[2], me[3], 0.3, me[4], me[5], 1.0, 0.0]])
    humans = np.array([[(*p, 0.3) for p in people]]).reshape(1, len(people), 5)
    policy = OrcaPolicy(CONFIG, safety_space=safety_space)
    np.testing.assert_array_equal(policy.act(robot, humans), reference(policy, robot, humans))


def test_whole_episodes_repeat_the_reference_step_for_step():
    sim = CrowdSim(scenario_config("dense"), 16)
    sim.reset(np.arange(16))
    policy = OrcaPolicy(sim.config)
    for _ in range(60):
        velocity = policy.act(sim.robot, sim.humans, ~sim.done)
        live = ~sim.done
        np.testing.assert_array_equal(velocity[live], reference(policy, sim.robot[live], sim.humans[live]))
        assert (velocity[~live] == 0).all()
        sim.step(velocity)


@pytest.mark.parametrize(
    ("who", "field", "value", "message"),
    [
        ("robot", 0, np.nan, "robot state holds a non-finite value"),
        ("robot", 3, np.inf, "robot state holds a non-finite value"),
        ("human", 1, np.nan, "human state holds a non-finite value"),
        ("robot", 4, 0.0, "radii must be > 0"),
        ("human", 4, -0.1, "radii must be > 0"),
    ],
)
def test_bad_states_are_named(who, field, value, message):
    sim = CrowdSim(CONFIG, 2)
    sim.reset([0, 1])
    robot, humans = sim.robot.copy(), sim.humans.copy()
    if who == "robot":
        robot[1, field] = value
    else:
        humans[1, 2, field] = value
    with pytest.raises(ValueError, match=message):
        OrcaPolicy(CONFIG).act(robot, humans)


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.tuples(coordinate, coordinate, speed, speed, st.booleans()), min_size=1, max_size=12),
    st.tuples(coordinate, coordinate, coordinate, coordinate),
)
def test_absent_humans_are_not_seen_whatever_they_hold(people, me):
    robot = np.array([[me[0], me[1], 0.0, 0.0, 0.3, me[2], me[3], 1.0, 0.0]])
    humans = np.array([[(x, y, vx, vy, 0.3) for x, y, vx, vy, _ in people]])
    mask = np.array([[here for *_, here in people]])
    policy = OrcaPolicy(CONFIG)
    expected = reference(policy, robot, humans, mask)
    humans[~mask] = np.nan  # an empty sensing slot may hold anything
    np.testing.assert_array_equal(policy.act(robot, humans, mask=mask), expected)
    kept = humans[mask][None] if mask.any() else np.zeros((1, 0, 5))
    np.testing.assert_array_equal(policy.act(robot, kept), expected)  # the same as leaving them out


def test_a_mask_with_finished_rows_and_a_wrong_shape():
    sim = CrowdSim(CONFIG, 3)
    sim.reset([0, 1, 2])
    mask = np.array([[True] * 5, [False, True, True, True, True], [True] * 5])
    live = np.array([True, True, False])
    out = OrcaPolicy(CONFIG).act(sim.robot, sim.humans, live, mask)
    np.testing.assert_array_equal(
        out[:2], reference(OrcaPolicy(CONFIG), sim.robot[:2], sim.humans[:2], mask[:2])
    )
    assert (out[2] == 0).all()
    with pytest.raises(ValueError, match=r"mask has shape \(3, 4\); expected \(3, 5\)"):
        OrcaPolicy(CONFIG).act(sim.robot, sim.humans, mask=np.ones((3, 4), bool))
