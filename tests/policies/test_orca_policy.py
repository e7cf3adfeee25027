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


def reference(policy: OrcaPolicy, robot: np.ndarray, humans: np.ndarray) -> np.ndarray:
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
