"""Value-lookahead and Q-planning policies on toy networks (and a smoke run of the real ones)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from mibe_lab.config import EnvConfig, PlanConfig, RewardConfig, discount_per_step
from mibe_lab.inductive_bias.rewards import reward
from mibe_lab.policies.learned import QPlanningPolicy, ValueLookaheadPolicy
from mibe_lab.sim.actions import NUM_ACTIONS, action_table, action_velocities, robot_frame_velocities
from mibe_lab.sim.events import step_events

ENV = EnvConfig()
GAMMA = 0.9
GAMMA_BAR = GAMMA ** (ENV.time_step * ENV.v_pref)
UP_FULL_SPEED = 1 + 4 * 16 + 4  # world frame: speed 1.0, heading pi/2
AT_GOAL_FULL_SPEED = 1 + 4 * 16 + 0  # robot-centric frame: speed 1.0 straight at the goal


def scene(humans=((4.0, 4.0, 0.0, 0.0),), b=1):
    """Robot at (0, -4) at rest facing up, goal (0, 4); humans ``(px, py, vx, vy)`` of radius 0.3."""
    robot = np.array([[0.0, -4.0, 0.0, 0.0, 0.3, 0.0, 4.0, 1.0, math.pi / 2]] * b)
    h = np.array([[list(x) + [0.3] for x in humans]] * b, dtype=float)
    return robot, h


class GoalValueNet(torch.nn.Module):
    """V(s) = -(distance to the goal): feature 0 of the robot-centric robot state."""

    kind, recurrent = "value", False

    def value(self, robot, humans, mask=None):
        return -robot[..., 0]


class GoalQNet(torch.nn.Module):
    """Q(s, a) = -(distance to the goal after action a); optional toy memory counting steps."""

    kind = "q"

    def __init__(self, recurrent=False, size=2):
        super().__init__()
        self.recurrent, self.size = recurrent, size
        table = torch.as_tensor(action_table(1.0), dtype=torch.float32)
        self.register_buffer("dx", table[:, 0] * torch.cos(table[:, 1]) * ENV.time_step)
        self.register_buffer("dy", table[:, 0] * torch.sin(table[:, 1]) * ENV.time_step)
        self.seen_hidden = []

    def q_values(self, robot, humans, mask=None, hidden=None):
        q = -torch.sqrt((robot[..., :1] - self.dx) ** 2 + self.dy**2)
        if not self.recurrent:
            return q, None
        b, n = humans.shape[0], humans.shape[2]
        hidden = torch.zeros(b, n + 1, self.size) if hidden is None else hidden
        self.seen_hidden.append(hidden.clone())
        return q, hidden + robot.shape[1]


def constant_velocity(humans, mask=None):
    nxt = humans.clone()
    nxt[..., :2] += ENV.time_step * humans[..., 2:4]
    return nxt


def test_discount_per_step():
    assert discount_per_step(0.9, EnvConfig(time_step=0.5, v_pref=2.0)) == pytest.approx(0.9)
    assert discount_per_step(0.9, ENV) == pytest.approx(GAMMA_BAR)


def test_value_lookahead_hand_computed():
    # no human within d_huma: straight up at 1 m/s leaves 7.75 m to go,
    # r = vartheta * (8 - 7.75) = 0.025 and no direction penalty (moving along the force);
    # value = 0.025 + gamma_bar * (-7.75)
    policy = ValueLookaheadPolicy(GoalValueNet(), ENV, RewardConfig(), gamma=GAMMA)
    robot, humans = scene()
    velocity = policy.act(robot, humans)
    assert policy.last_decision.action.tolist() == [UP_FULL_SPEED]
    np.testing.assert_allclose(velocity, [[0.0, 1.0]], atol=1e-12)
    assert policy.last_decision.value[0] == pytest.approx(0.025 - GAMMA_BAR * 7.75, abs=1e-5)


def oracle_lookahead(robot, humans, reward_config, env=ENV):
    """One action at a time in float64 with the simulator's own functions."""
    values = []
    for a in range(NUM_ACTIONS):
        velocity, theta = action_velocities(np.array([a]), robot[:, 8], env.v_pref, env.kinematics)
        nxt = robot.copy()
        nxt[:, 2:4], nxt[:, 8] = velocity, theta
        nxt[:, :2] += ENV.time_step * velocity
        nh = humans.copy()
        nh[..., :2] += ENV.time_step * humans[..., 2:4]
        events = step_events(robot, humans, nxt, nh, d_safe=ENV.d_safe)
        r = reward(reward_config, robot, humans, nxt, nh, events, ENV.time_step)[0]
        done = events.collision[0] or events.success[0]
        dg = np.hypot(*(nxt[0, 5:7] - nxt[0, :2]))
        values.append(r if done else r - GAMMA_BAR * dg)
    return np.array(values)


@pytest.mark.parametrize(
    ("kind", "kinematics"), [("mibe", "holonomic"), ("crowdnav", "holonomic"), ("sg_dqn", "unicycle")]
)
def test_value_lookahead_avoids_a_human_like_the_oracle(kind, kinematics):
    # a human just ahead: going straight up collides (the closest approach is < 0.6 m)
    env = EnvConfig(kinematics=kinematics)
    robot, humans = scene(((0.0, -3.25, 0.0, -0.5), (3.0, 3.0, 0.0, 0.0)))
    policy = ValueLookaheadPolicy(GoalValueNet(), env, RewardConfig(kind=kind), gamma=GAMMA)
    policy.act(robot, humans)
    expected = oracle_lookahead(robot, humans, RewardConfig(kind=kind), env)
    np.testing.assert_allclose(policy.lookahead_values(robot, humans)[0].numpy(), expected, atol=1e-5)
    assert policy.last_decision.action[0] == expected.argmax()
    if kinematics == "holonomic":
        assert expected.argmax() != UP_FULL_SPEED
        assert expected[UP_FULL_SPEED] == pytest.approx(RewardConfig(kind=kind).tau, abs=0.1)


@pytest.mark.parametrize("which", ["value", "q"])
def test_epsilon_one_is_random_and_reproducible(which):
    robot, humans = scene(b=64)

    def make(seed):
        if which == "value":
            return ValueLookaheadPolicy(
                GoalValueNet(), ENV, RewardConfig(), gamma=GAMMA, epsilon=1.0, seed=seed
            )
        return QPlanningPolicy(
            GoalQNet(),
            constant_velocity,
            ENV,
            RewardConfig(),
            PlanConfig(width=2, depth=2),
            gamma=GAMMA,
            epsilon=1.0,
            seed=seed,
        )

    runs = []
    for seed in (7, 7, 8):
        policy = make(seed)
        actions = []
        for _ in range(3):
            velocity = policy.act(robot, humans)
            assert velocity.shape == (64, 2) and policy.last_decision.value.shape == (64,)
            if which == "q":  # robot-centric indices
                expected = robot_frame_velocities(policy.last_decision.action, robot, ENV.v_pref)
            else:  # world-frame indices
                expected = action_velocities(policy.last_decision.action, robot[:, 8], ENV.v_pref)[0]
            np.testing.assert_allclose(velocity, expected, atol=1e-12)
            actions.append(policy.last_decision.action.copy())
        runs.append(np.stack(actions))
    assert np.array_equal(runs[0], runs[1]) and not np.array_equal(runs[0], runs[2])
    assert len(np.unique(runs[0])) > 40  # 192 uniform draws over 81 actions


@pytest.mark.parametrize("which", ["value", "q"])
def test_a_decision_reads_back_through_the_one_action_model(which):
    """``Decision.action`` read in ``Decision.frame`` by ``sim.actions.velocities`` is the velocity;
    rows that are not live stop, with action 0 and no value (NaN), and ``act`` is ``decide``'s
    velocity. Regression: the live-row path left ``last_values`` one row per *live* episode."""
    from mibe_lab.sim.actions import velocities

    robot, humans = scene(b=5)
    if which == "value":
        policy = ValueLookaheadPolicy(GoalValueNet(), ENV, RewardConfig(), gamma=GAMMA, epsilon=0.5)
    else:
        policy = QPlanningPolicy(
            GoalQNet(),
            constant_velocity,
            ENV,
            RewardConfig(),
            PlanConfig(width=2, depth=2),
            gamma=GAMMA,
            epsilon=0.5,
        )
    live = np.array([True, False, True, True, False])
    decision = policy.decide(robot, humans, live)
    assert decision is policy.last_decision and decision.frame == ("world" if which == "value" else "robot")
    assert decision.action.shape == decision.value.shape == (5,)
    assert decision.action[~live].tolist() == [0, 0] and np.isnan(decision.value[~live]).all()
    assert np.isfinite(decision.value[live]).all()
    expected, _ = velocities(decision.action, robot, frame=decision.frame, v_pref=ENV.v_pref)
    np.testing.assert_allclose(decision.velocity[live], expected[live], atol=1e-12)
    np.testing.assert_array_equal(decision.velocity[~live], 0.0)


@pytest.mark.parametrize(
    "plan_config", [PlanConfig(enabled=False), PlanConfig(width=2, depth=1), PlanConfig(width=2, depth=5)]
)
def test_q_planning_heads_for_the_goal(plan_config):
    policy = QPlanningPolicy(
        GoalQNet(), constant_velocity, ENV, RewardConfig(), plan_config, gamma=GAMMA, keep_tree=True
    )
    # goal to the right: robot-centric "straight at the goal" is world +x
    robot, humans = scene(b=2)
    robot[1, 5:7] = (4.0, -4.0)
    velocity = policy.act(robot, humans)
    assert policy.last_decision.action.tolist() == [AT_GOAL_FULL_SPEED] * 2
    np.testing.assert_allclose(velocity, [[0.0, 1.0], [1.0, 0.0]], atol=1e-6)
    np.testing.assert_allclose(policy.last_decision.value, policy.last_plan.value.numpy())
    assert len(policy.last_plan.tree) == (plan_config.depth if plan_config.enabled else 1)


def test_reset_zeroes_hidden_only_for_given_indices():
    net = GoalQNet(recurrent=True)
    policy = QPlanningPolicy(
        net, constant_velocity, ENV, RewardConfig(), PlanConfig(width=2, depth=3), gamma=GAMMA
    )
    robot, humans = scene(b=3)
    policy.reset(3)
    for _ in range(3):
        policy.act(robot, humans)
    assert torch.equal(policy.hidden, torch.full((3, 2, 2), 3.0))  # one step of memory per act
    policy.reset(3, indices=np.array([1]))
    assert policy.hidden[:, 0, 0].tolist() == [3.0, 0.0, 3.0]
    net.seen_hidden.clear()
    policy.act(robot, humans)
    assert net.seen_hidden[0][:, 0, 0].tolist() == [3.0, 0.0, 3.0]  # the root sees the episode memory
    assert policy.hidden[:, 0, 0].tolist() == [4.0, 1.0, 4.0]
    policy.reset(3)
    assert policy.hidden is None
    policy.act(robot, humans)
    with pytest.raises(ValueError, match="reset"):
        policy.act(*scene(b=2))  # hidden state is for 3 episodes


def test_wrong_network_kinds_are_refused():
    with pytest.raises(ValueError):
        ValueLookaheadPolicy(GoalQNet(), ENV, RewardConfig(), gamma=GAMMA)
    with pytest.raises(ValueError):
        QPlanningPolicy(GoalValueNet(), constant_velocity, ENV, RewardConfig(), PlanConfig(), gamma=GAMMA)
    with pytest.raises(ValueError):
        ValueLookaheadPolicy(GoalValueNet(), ENV, RewardConfig(), gamma=GAMMA, epsilon=1.5)


def test_real_networks_smoke():
    nets = pytest.importorskip("mibe_lab.nets")
    if not hasattr(nets, "make_network"):
        pytest.skip("mibe_lab.nets.make_network not available yet")
    torch.manual_seed(0)
    robot, humans = scene(((1.0, 0.0, -0.5, 0.0), (-1.0, 1.0, 0.5, 0.0)), b=2)
    for name in ("cadrl", "lstm_rl", "sarl", "rgl", "sg_dqn", "mibe"):
        net = nets.make_network(name).eval()
        if net.kind == "value":
            policy = ValueLookaheadPolicy(net, ENV, RewardConfig(), gamma=GAMMA)
        else:
            predictor = nets.StatePredictor(ENV.time_step).eval()
            policy = QPlanningPolicy(
                net, predictor, ENV, RewardConfig(), PlanConfig(width=2, depth=3), gamma=GAMMA
            )
        policy.reset(2)
        for _ in range(2):
            velocity = policy.act(robot, humans)
            assert velocity.shape == (2, 2) and np.isfinite(velocity).all(), name
            assert np.linalg.norm(velocity, axis=-1).max() <= ENV.v_pref + 1e-6
        assert policy.last_decision.action.shape == (2,) and policy.last_decision.value.shape == (2,)


def test_live_rows_only_planned_and_memory_kept():
    """Finished episodes are not planned for; running ones act exactly as if alone."""
    import numpy as np

    from mibe_lab.config import GENERAL_DENSE, PlanConfig, RewardConfig
    from mibe_lab.nets import make_network
    from mibe_lab.nets.state_predictor import ConstantVelocityPredictor
    from mibe_lab.policies.learned import QPlanningPolicy
    from mibe_lab.sim.crowd import CrowdSim

    torch.manual_seed(0)
    net = make_network("mibe")
    pol = QPlanningPolicy(
        net,
        ConstantVelocityPredictor(0.25),
        GENERAL_DENSE,
        RewardConfig(),
        PlanConfig(width=2, depth=2),
        gamma=0.9,
    )
    sim = CrowdSim(GENERAL_DENSE, 3)
    sim.reset([0, 1, 2])
    pol.reset(3)
    pol.act(sim.robot, sim.humans)
    before = pol.hidden.clone()
    live = np.array([True, False, True])
    v = pol.act(sim.robot, sim.humans, live=live)
    assert np.all(v[1] == 0)
    assert torch.equal(pol.hidden[1], before[1])
    assert not torch.equal(pol.hidden[0], before[0])


def _mibe_window_policy(window=4):
    from mibe_lab.config import GENERAL_DENSE
    from mibe_lab.nets import make_network
    from mibe_lab.nets.state_predictor import ConstantVelocityPredictor

    torch.manual_seed(0)
    net = make_network("mibe").eval()
    return QPlanningPolicy(
        net,
        ConstantVelocityPredictor(0.25),
        GENERAL_DENSE,
        RewardConfig(),
        PlanConfig(enabled=False, width=1, depth=1),
        gamma=0.9,
        memory="window",
        window=window,
    )


def _states(steps=6, b=2):
    from mibe_lab.config import GENERAL_DENSE
    from mibe_lab.policies.orca import OrcaPolicy
    from mibe_lab.sim.crowd import CrowdSim

    sim, orca = CrowdSim(GENERAL_DENSE, b), OrcaPolicy(GENERAL_DENSE)
    sim.reset(list(range(b)))
    robots, humans = [], []
    for _ in range(steps):
        robots.append(sim.robot.copy())
        humans.append(sim.humans.copy())
        sim.step(orca.act(sim.robot, sim.humans))
    return np.stack(robots, 1), np.stack(humans, 1)  # (B, T, ...)


def _window_q(net, robots, humans):
    """Q of the last state of each window, from zero memory: what the trainer regresses."""
    from mibe_lab.nets.base import featurize

    b, w = robots.shape[:2]
    f = featurize(robots.reshape(b * w, -1), humans.reshape(b * w, *humans.shape[2:]))
    with torch.no_grad():
        q, _ = net.q_values(f.robot.reshape(b, w, -1), f.humans.reshape(b, w, *f.humans.shape[1:]))
    return q[:, -1]


def test_window_memory_sees_exactly_the_training_window():
    policy = _mibe_window_policy(window=4)
    robots, humans = _states(steps=6)
    policy.reset(2)
    for t in range(6):
        policy.act(robots[:, t], humans[:, t])
        first = np.repeat(robots[:, :1], 3, 1), np.repeat(humans[:, :1], 3, 1)  # left padding
        window_r = np.concatenate([first[0], robots[:, : t + 1]], 1)[:, -4:]
        window_h = np.concatenate([first[1], humans[:, : t + 1]], 1)[:, -4:]
        expected = _window_q(policy.net, window_r, window_h)
        torch.testing.assert_close(policy.last_plan.root_q, expected, atol=1e-5, rtol=1e-5)
    assert policy.hidden is None  # nothing carried between steps


def test_window_memory_restarts_at_reset_and_follows_live_rows():
    robots, humans = _states(steps=5, b=3)
    a, b = _mibe_window_policy(), _mibe_window_policy()
    a.reset(3)
    b.reset(3)
    for t in range(3):
        a.act(robots[:, t], humans[:, t])
        b.act(robots[:, t], humans[:, t])
    a.reset(3, indices=np.array([1]))  # row 1 starts a new episode at state 3
    live = np.array([True, True, False])
    a.act(robots[:, 3], humans[:, 3], live=live)
    fresh = _mibe_window_policy()
    fresh.reset(1)
    fresh.act(robots[1:2, 3], humans[1:2, 3])
    torch.testing.assert_close(a.last_plan.root_q[1], fresh.last_plan.root_q[0], atol=1e-5, rtol=1e-5)
    b.act(robots[:, 3], humans[:, 3])
    torch.testing.assert_close(a.last_plan.root_q[0], b.last_plan.root_q[0], atol=1e-5, rtol=1e-5)
    np.testing.assert_allclose(a.past[0][2], robots[2, :3])  # a finished row keeps its window
    with pytest.raises(ValueError, match="memory="):
        QPlanningPolicy(
            a.net, a.predictor, a.env_config, RewardConfig(), PlanConfig(), gamma=0.9, memory="forever"
        )


@pytest.mark.parametrize("name", ["cadrl", "lstm_rl", "sarl", "rgl", "sg_dqn", "mibe"])
def test_a_masked_human_is_not_seen(name):
    """Acting with a masked slot (holding a human on the robot's path) equals acting without it."""
    from mibe_lab.config import GENERAL_DENSE
    from mibe_lab.nets import make_network
    from mibe_lab.nets.state_predictor import StatePredictor

    torch.manual_seed(0)
    robots, humans = _states(steps=4, b=2)
    blocker = np.array([0.0, 0.0, 0.0, 0.0, 0.3])  # garbage in the masked slot: right ahead of the robot
    padded = np.concatenate([humans, np.broadcast_to(blocker, (*humans.shape[:2], 1, 5))], 2)
    mask = np.ones(padded.shape[:3], dtype=bool)
    mask[..., -1] = False
    net = make_network(name).eval()
    predictor = StatePredictor(GENERAL_DENSE.time_step).eval()

    def policy():
        if net.kind == "value":
            return ValueLookaheadPolicy(net, GENERAL_DENSE, RewardConfig(), gamma=GAMMA)
        return QPlanningPolicy(
            net,
            predictor,
            GENERAL_DENSE,
            RewardConfig(),
            PlanConfig(width=2, depth=2),
            gamma=GAMMA,
            memory="window",
        )

    alone, masked = policy(), policy()
    alone.reset(2)
    masked.reset(2)
    for t in range(robots.shape[1]):
        want = alone.decide(robots[:, t], humans[:, t])
        got = masked.decide(robots[:, t], padded[:, t], None, mask[:, t])
        np.testing.assert_array_equal(got.action, want.action)
        np.testing.assert_allclose(got.value, want.value, rtol=1e-5, atol=1e-5)
    with pytest.raises(ValueError, match="mask has shape"):
        masked.decide(robots[:, 0], padded[:, 0], None, mask[:1, 0])


def test_cadrl_with_nobody_in_sight_values_a_standing_human_out_of_reach():
    from mibe_lab.config import GENERAL_DENSE
    from mibe_lab.nets import make_network

    torch.manual_seed(0)
    net = make_network("cadrl").eval()
    policy = ValueLookaheadPolicy(net, GENERAL_DENSE, RewardConfig(), gamma=GAMMA)
    robot, humans = scene(((1.0, 0.0, -0.5, 0.0), (-1.0, 1.0, 0.5, 0.0)), b=2)
    mask = np.array([[False, False], [True, False]])
    got = policy.lookahead_values(robot, humans, mask)
    phantom = humans.copy()
    phantom[0, 0] = [0.0, -4.0 - GENERAL_DENSE.sensing_range, 0.0, 0.0, GENERAL_DENSE.human_radius]
    want = policy.lookahead_values(robot, phantom, np.array([[True, False], [True, False]]))
    torch.testing.assert_close(got, want)
    with pytest.raises(ValueError, match="at least one present human"):
        net.value(torch.zeros(1, 1, 6), torch.zeros(1, 1, 1, 7), torch.zeros(1, 1, 1, dtype=torch.bool))
