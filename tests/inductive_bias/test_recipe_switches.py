"""The recipe switches of the reward: APF distance reading (eq. 13/15) and collision-step terms (eq. 19)."""

import numpy as np
import pytest

from mibe_lab.config import RewardConfig
from mibe_lab.inductive_bias import apf, rewards
from mibe_lab.sim.events import step_events


def _robot(x=0.0, y=0.0, vx=0.0, vy=0.0, gx=0.0, gy=4.0):
    return np.array([[x, y, vx, vy, 0.3, gx, gy, 1.0, np.pi / 2]])


def _human(x, y, vx=0.0, vy=0.0):
    return np.array([[[x, y, vx, vy, 0.3]]])


def test_centre_reading_by_hand():
    robot, human = _robot(), _human(1.0, 0.0)
    # centre distance 1 m: phi * (1/1 - 1/3) / 1^2 = 2/3, pointing from the human to the robot (-x)
    force = apf.repulsive_force(robot, human, distance="centre")
    np.testing.assert_allclose(force[0, 0], [-2 / 3, 0.0], atol=1e-12)
    # surface distance 0.4 m: (1/0.4 - 1/3) / 0.16 = 13.5417
    force = apf.repulsive_force(robot, human, distance="surface")
    np.testing.assert_allclose(force[0, 0], [-(2.5 - 1 / 3) / 0.16, 0.0], atol=1e-9)
    potential = apf.repulsive_potential(robot, human, distance="centre")
    np.testing.assert_allclose(potential, [[0.5 * (1 - 1 / 3) ** 2]], atol=1e-12)


def test_readings_differ_in_reach():
    robot, human = _robot(), _human(3.3, 0.0)  # 3.3 m between centres, 2.7 m between surfaces
    assert apf.repulsive_force(robot, human, distance="centre")[0, 0, 0] == 0.0
    assert apf.repulsive_force(robot, human, distance="surface")[0, 0, 0] < 0.0


def test_direction_reward_follows_the_config_reading():
    # a human 3.3 m to the right: only the surface reading bends the force away from the goal
    robot, human = _robot(), _human(3.3, 0.0)
    moved = _robot(0.0, 0.25, 0.0, 1.0)
    centre = apf.direction_reward(RewardConfig(apf_distance="centre"), robot, human, moved)
    surface = apf.direction_reward(RewardConfig(apf_distance="surface"), robot, human, moved)
    assert centre[0] == 0.0 and surface[0] < 0.0
    # resultant (-(1/2.7 - 1/3)/2.7^2, 4): angle atan2(4, -0.00521) - pi/2, over pi, times zeta
    fx = -(1 / 2.7 - 1 / 3) / 2.7**2
    expected = -0.1 * (np.arctan2(4.0, fx) - np.pi / 2) / np.pi
    np.testing.assert_allclose(surface, [expected], rtol=1e-9)


def test_unknown_reading_is_rejected():
    with pytest.raises(ValueError, match="distance='middle'"):
        apf.repulsive_force(_robot(), _human(1.0, 0.0), distance="middle")
    with pytest.raises(ValueError, match="apf_distance='middle'"):
        RewardConfig(apf_distance="middle")
    with pytest.raises(ValueError, match="collision_terms='all'"):
        RewardConfig(collision_terms="all")


def test_collision_step_literal_vs_tau_only_by_hand():
    # the robot moves 0.5 m up into a human standing 0.8 m above it: closest approach 0.3 m between
    # centres, so a penetration of 0.3 m (separation -0.3); progress 0.1 * 0.5 = 0.05
    robot = _robot(0.0, 0.0, 0.0, 0.0, 0.0, 4.0)
    nxt = _robot(0.0, 0.5, 0.0, 2.0, 0.0, 4.0)
    human = _human(0.0, 0.8)
    events = step_events(robot, human, nxt, human, d_safe=0.2)
    assert events.collision[0]
    np.testing.assert_allclose(events.separation, [[-0.3]], atol=1e-12)
    kind = dict(kind="mibe_position")
    tau_only = rewards.reward(RewardConfig(**kind), robot, human, nxt, human, events, 0.25)
    literal = rewards.reward(
        RewardConfig(**kind, collision_terms="literal"), robot, human, nxt, human, events, 0.25
    )
    np.testing.assert_allclose(tau_only, [-0.25], atol=1e-12)
    np.testing.assert_allclose(literal, [0.05 - 0.25 + (-0.3 - 0.2)], atol=1e-12)  # -0.70


def test_literal_equals_tau_only_without_collision():
    robot, nxt = _robot(), _robot(0.0, 0.25, 0.0, 1.0)
    human = _human(0.7, 0.2)  # within d_safe (0.1 m apart) but no collision
    events = step_events(robot, human, nxt, human, d_safe=0.2)
    assert not events.collision[0]
    a = rewards.reward(RewardConfig(), robot, human, nxt, human, events, 0.25)
    b = rewards.reward(RewardConfig(collision_terms="literal"), robot, human, nxt, human, events, 0.25)
    np.testing.assert_array_equal(a, b)


def test_goal_alignment_by_hand():
    robot, human = _robot(), _human(0.0, 0.7)  # a human between the robot and its goal, 0.1 m apart
    # surface: repulsion (1/0.1 - 1/3)/0.01 = 966.7 down, attraction 4 up: the force points away
    surface = apf.goal_alignment(RewardConfig(apf_distance="surface"), robot, human)
    # centre: (1/0.7 - 1/3)/0.49 = 2.23 down, the force still points at the goal
    centre = apf.goal_alignment(RewardConfig(apf_distance="centre"), robot, human)
    np.testing.assert_allclose([surface[0], centre[0]], [-1.0, 1.0], atol=1e-12)
    far = _human(5.0, 0.0)
    assert apf.goal_alignment(RewardConfig(), robot, far)[0] == pytest.approx(1.0)
    at_goal = _robot(0.0, 4.0)
    assert apf.goal_alignment(RewardConfig(), at_goal, far)[0] == 1.0  # no force: no direction


def test_unvalidated_reward_is_the_same_number():
    from mibe_lab.config import scenario_config
    from mibe_lab.policies import make_policy
    from mibe_lab.sim.crowd import CrowdSim

    env = scenario_config("general_dense")
    sim, orca = CrowdSim(env, 8), make_policy("orca", env)
    sim.reset(np.arange(8))
    for _ in range(6):
        robot, humans = sim.robot.copy(), sim.humans.copy()
        events = sim.step(orca.act(sim.robot, sim.humans))
        for kind in ("mibe", "mibe_position", "crowdnav", "sg_dqn"):
            cfg = RewardConfig(kind=kind)
            checked = rewards.reward(cfg, robot, humans, sim.robot, sim.humans, events, 0.25)
            unchecked = rewards.reward(
                cfg, robot, humans, sim.robot, sim.humans, events, 0.25, validate=False
            )
            np.testing.assert_array_equal(checked, unchecked)


def test_orca_policy_still_names_bad_states():
    from mibe_lab.config import scenario_config
    from mibe_lab.policies import make_policy

    orca = make_policy("orca", scenario_config("general_dense"))
    robot, humans = _robot(), _human(1.0, 0.0)
    assert np.isfinite(orca.act(robot, humans)).all()
    bad = robot.copy()
    bad[0, 0] = np.nan
    with pytest.raises(ValueError, match="robot state holds a non-finite"):
        orca.act(bad, humans)
    thin = humans.copy()
    thin[..., 4] = -0.1
    with pytest.raises(ValueError, match="radii must be > 0"):
        orca.act(robot, thin)
