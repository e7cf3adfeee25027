"""The safety shield: hand-computed sweeps, hand-built scenes, invariants over random scenes."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from mibe_lab.config import EnvConfig, PlanConfig, RewardConfig, ShieldConfig, scenario_config
from mibe_lab.evaluate import compute_metrics, run_episodes
from mibe_lab.exercises import check_shield_choice, check_swept_clearance, solutions
from mibe_lab.nets.state_predictor import ConstantVelocityPredictor
from mibe_lab.policies.learned import QPlanningPolicy, ValueLookaheadPolicy
from mibe_lab.policies.orca import OrcaPolicy
from mibe_lab.policies.shield import TIERS, Shielded, choose, predict_humans, sweep_clearance
from mibe_lab.policies.shield_rule import clear_steps, latest_choice
from mibe_lab.sim.actions import NUM_ACTIONS, action_table, action_velocities, robot_frame_velocities
from mibe_lab.sim.crowd import CrowdSim

ENV = EnvConfig()
GAMMA = 0.9


def scene(humans=((4.0, 4.0, 0.0, 0.0),), robot=(0.0, -4.0), goal=(0.0, 4.0), b=1):
    """Robot at rest facing its goal; humans ``(px, py, vx, vy)`` of radius 0.3."""
    theta = math.atan2(goal[1] - robot[1], goal[0] - robot[0])
    r = np.array([[robot[0], robot[1], 0.0, 0.0, 0.3, goal[0], goal[1], 1.0, theta]] * b)
    h = np.array([[list(x) + [0.3] for x in humans]] * b, dtype=float)
    return r, h


class StraightToGoal:
    """A policy with no ranking: full speed at the goal, whatever is in the way."""

    name = "straight"

    def reset(self, batch_size, indices=None):
        pass

    def act(self, robot, humans, live=None):
        delta = robot[:, 5:7] - robot[:, :2]
        out = delta / np.maximum(np.linalg.norm(delta, axis=-1, keepdims=True), 1e-12) * robot[:, 7:8]
        return out if live is None else np.where(live[:, None], out, 0.0)


class GoalQNet(torch.nn.Module):
    """Q(s, a) = -(distance to the goal after robot-centric action a)."""

    kind, recurrent = "q", False

    def __init__(self):
        super().__init__()
        table = torch.as_tensor(action_table(1.0), dtype=torch.float32)
        self.register_buffer("dx", table[:, 0] * torch.cos(table[:, 1]) * ENV.time_step)
        self.register_buffer("dy", table[:, 0] * torch.sin(table[:, 1]) * ENV.time_step)

    def q_values(self, robot, humans, mask=None, hidden=None):
        return -torch.sqrt((robot[..., :1] - self.dx) ** 2 + self.dy**2), None


class GoalValueNet(torch.nn.Module):
    """V(s) = -(distance to the goal)."""

    kind, recurrent = "value", False

    def value(self, robot, humans, mask=None):
        return -robot[..., 0]


def q_policy():
    return QPlanningPolicy(
        GoalQNet(),
        ConstantVelocityPredictor(dt=ENV.time_step),
        ENV,
        RewardConfig(),
        PlanConfig(enabled=False),
        gamma=GAMMA,
    )


def value_policy():
    return ValueLookaheadPolicy(GoalValueNet(), ENV, RewardConfig(), gamma=GAMMA)


def current_gap(robot, humans):
    """``(N,)`` surface distance from the robot to each human now (first row)."""
    return np.sqrt(((humans[0, :, :2] - robot[0, :2]) ** 2).sum(-1)) - humans[0, :, 4] - robot[0, 4]


def step_in_sim(robot, humans, velocity):
    """One simulator step from a hand-built state; humans' goals are where they stand."""
    sim = CrowdSim(EnvConfig(num_circle_humans=humans.shape[1]), len(robot))
    sim.reset([0] * len(robot))
    sim.robot, sim.humans = robot.copy(), humans.copy()
    sim.human_goals = humans[..., :2].copy()
    return sim.step(velocity)


# ---- configuration ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("horizon_steps", 0),
        ("horizon_steps", 1.5),
        ("horizon_steps", True),
        ("margin", -0.1),
        ("prediction", "oracle"),
        ("fallback", "nearest"),
    ],
)
def test_config_rejects_bad_values(field, value):
    with pytest.raises(ValueError, match=field):
        ShieldConfig(**{field: value})


def test_learned_prediction_needs_a_predictor():
    with pytest.raises(ValueError, match="predictor"):
        Shielded(OrcaPolicy(ENV), ENV, ShieldConfig(prediction="learned"))
    # the Q policy's predictor here walks at constant velocity: the same choice as the default
    learned = Shielded(q_policy(), ENV, ShieldConfig(prediction="learned"))
    robot, humans = scene(((0.0, -3.18, 0.0, 0.0), (0.8, -3.0, -0.5, 0.0), (4.0, 4.0, 0.0, 0.0)))
    np.testing.assert_allclose(learned.act(robot, humans), Shielded(q_policy(), ENV).act(robot, humans))
    assert learned.last_choice[0] != 0


# ---- the sweep, by hand --------------------------------------------------------------------


def test_sweep_head_on_by_hand():
    # robot at the origin moving +x at 1 m/s, a still human 2 m ahead; radii 0.3 + 0.3
    robot, humans = scene(((2.0, 0.0, 0.0, 0.0),), robot=(0.0, 0.0), goal=(5.0, 0.0))
    velocity = np.array([[[1.0, 0.0], [0.0, 0.0], [-1.0, 0.0]]])
    for horizon, expected in ((1.0, [0.4, 1.4, 1.4]), (2.0, [-0.6, 1.4, 1.4])):
        knots = predict_humans(humans, 4, horizon / 4)
        got = sweep_clearance(robot, velocity, knots, humans[..., 4], horizon)[0, :, 0]
        np.testing.assert_allclose(got, expected, atol=1e-12)


def test_sweep_crossing_by_hand():
    # the robot stands still; a human from (1, -1) walks up at 1 m/s: closest at t = 1 s, 1 m away
    robot, humans = scene(((1.0, -1.0, 0.0, 1.0),), robot=(0.0, 0.0), goal=(0.0, 4.0))
    still = np.zeros((1, 1, 2))
    for horizon, centre in ((0.5, math.hypot(1.0, 0.5)), (1.0, 1.0), (3.0, 1.0)):
        knots = predict_humans(humans, 2, horizon / 2)
        got = sweep_clearance(robot, still, knots, humans[..., 4], horizon)[0, 0, 0]
        assert got == pytest.approx(centre - 0.6, abs=1e-12)


coordinate = st.floats(-4.0, 4.0, allow_nan=False)
speed = st.floats(-1.0, 1.0, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.tuples(coordinate, coordinate, speed, speed), min_size=1, max_size=6),
    st.tuples(coordinate, coordinate),
    st.lists(st.tuples(speed, speed), min_size=1, max_size=4),
    st.integers(1, 8),
)
def test_sweep_matches_dense_sampling(humans, start, velocities, steps):
    robot, h = scene(tuple(humans), robot=start, goal=(0.0, 4.0))
    v = np.array([velocities], dtype=float)
    horizon = steps * ENV.time_step
    got = sweep_clearance(robot, v, predict_humans(h, steps, ENV.time_step), h[..., 4], horizon)
    t = np.linspace(0.0, horizon, 4001)[:, None, None, None, None]  # (T, B, K, N, 2)
    rel = (h[None, :, None, :, :2] + h[None, :, None, :, 2:4] * t) - (
        robot[None, :, None, None, :2] + v[None, :, :, None] * t
    )
    sampled = np.sqrt((rel**2).sum(-1)).min(0) - 0.6  # (1, K, N)
    gap = 2 * math.sqrt(8) * horizon / 4000  # relative speed <= 2 sqrt(2) m/s
    assert np.all(got <= sampled + 1e-9) and np.all(got >= sampled - gap)


def test_learned_predictor_rollout_matches_constant_velocity():
    robot, humans = scene(((1.0, -2.0, 0.5, 0.5), (-2.0, 1.0, 0.3, -0.8)))
    knots = predict_humans(humans, 6, ENV.time_step, ConstantVelocityPredictor(dt=ENV.time_step))
    straight = predict_humans(humans, 6, ENV.time_step)
    assert knots.shape == (1, 7, 2, 2) and straight.shape == (1, 2, 2, 2)
    np.testing.assert_allclose(knots[:, -1], straight[:, -1], atol=1e-5)
    v = np.array([[[0.0, 1.0], [0.7, 0.7], [0.0, 0.0]]])
    np.testing.assert_allclose(
        sweep_clearance(robot, v, knots, humans[..., 4], 1.5),
        sweep_clearance(robot, v, straight, humans[..., 4], 1.5),
        atol=1e-5,
    )


# ---- the choice, by hand -------------------------------------------------------------------


def test_choose_by_hand():
    distances = (0.2, 0.0)
    ranking = np.array([[np.inf, 3.0, 2.0, 1.0]] * 4)
    clearance = np.array(
        [
            [[0.5], [0.5], [0.5], [0.5]],  # the policy's own velocity passes: kept
            [[0.1], [0.1], [0.3], [0.25]],  # own fails the discomfort test: best-ranked passing (2)
            [[0.1], [-0.1], [0.05], [0.15]],  # none passes 0.2; contact test: best-ranked of 0, 2, 3 -> 0
            [[-0.3], [-0.1], [-0.2], [-0.1]],  # every sweep touches: widest (1 and 3), better ranked (1)
        ]
    )
    current = np.full((4, 1), 1.0)
    choice, tier = choose(clearance, current, ranking, distances)
    assert choice.tolist() == [0, 2, 0, 1] and tier.tolist() == [1, 1, 2, 3]


def test_clear_steps_by_hand():
    # a human 2 m ahead walks at the robot at 1 m/s; radii 0.3 + 0.3, so a 1.4 m surface gap
    robot, humans = scene(((2.0, -4.0, -1.0, 0.0),), robot=(0.0, -4.0))
    candidates = np.array([[[0.0, 0.0], [-1.0, 0.0], [1.0, 0.0]]])  # hold, flee, meet it
    times = 0.25 * np.arange(9)[None, :, None, None]  # 8 steps of 0.25 s
    knots = humans[:, None, :, :2] + humans[:, None, :, 2:4] * times
    steps = clear_steps(robot, candidates, humans, np.array([[1.4]]), 0.0, 0.25, knots)
    # closing at 1, 0 and 2 m/s: the gap lasts 1.4 s (5 steps), the whole 2 s, 0.7 s (2 steps)
    assert steps.tolist() == [[5, 8, 2]]
    # a margin of 0.5 m: 0.9 s (3 steps), 8, 0.45 s (1 step)
    assert clear_steps(robot, candidates, humans, np.array([[1.4]]), 0.5, 0.25, knots).tolist() == [[3, 8, 1]]


def test_latest_choice_by_hand():
    clearance = np.array([[[-0.1], [-0.3], [-0.2], [-0.2]]])
    ranking = np.array([[np.inf, 1.0, 3.0, 2.0]])
    # the most steps clear wins over the widest sweep (0); among 2 and 3 (equally wide) the better ranked
    assert latest_choice(clearance, ranking, np.array([[5, 6, 7, 7]])).tolist() == [2]
    assert latest_choice(clearance, ranking, np.array([[7, 7, 7, 7]])).tolist() == [0]  # widest


def test_latest_fallback_takes_the_latest_contact_where_nothing_passes():
    # four humans closing in from every side at 1 m/s: every candidate touches one within 1 s
    ring = [
        (1.0 * math.cos(a), -4.0 + 1.0 * math.sin(a), -math.cos(a), -math.sin(a)) for a in (0, 1.6, 3.1, 4.7)
    ]
    robot, humans = scene(tuple(ring), robot=(0.0, -4.0))
    widest = Shielded(StraightToGoal(), ENV, ShieldConfig())
    latest = Shielded(StraightToGoal(), ENV, ShieldConfig(fallback="latest"))
    widest.act(robot, humans)
    velocity = latest.act(robot, humans)
    assert widest.last_tier[0] == latest.last_tier[0] == 3
    own = StraightToGoal().act(robot, humans)
    candidates = np.concatenate([own[:, None], latest._action_velocities(robot)], 1)
    times = ENV.time_step * np.arange(5)[None, :, None, None]
    knots = humans[:, None, :, :2] + humans[:, None, :, 2:4] * times
    current = np.hypot(*(humans[0, :, :2] - robot[0, :2]).T)[None] - 0.6
    steps = clear_steps(robot, candidates, humans, current, 0.0, ENV.time_step, knots)
    assert steps[0, latest.last_choice[0]] == steps.max()
    np.testing.assert_array_equal(velocity[0], candidates[0, latest.last_choice[0]])


def test_choose_inside_the_margin_may_hold_or_open_the_gap():
    # already 0.1 m from a human (inside d_safe): holding 0.1 passes, closing to 0.09 does not
    clearance = np.array([[[0.09], [0.1], [0.3]]])
    choice, tier = choose(clearance, np.array([[0.1]]), np.array([[np.inf, 2.0, 1.0]]), (0.2, 0.0))
    assert choice.tolist() == [1] and tier.tolist() == [1]


# ---- hand-built scenes in the simulator ------------------------------------------------------

BLOCKED = ((0.0, -3.18, 0.0, 0.0), (4.0, 4.0, 0.0, 0.0))
"""A still human 0.82 m ahead of the robot (0.22 m surface gap): full speed at the goal touches it."""


@pytest.mark.parametrize("make", [StraightToGoal, q_policy], ids=["no_ranking", "q"])
def test_shield_prevents_the_next_step_collision(make):
    robot, humans = scene(BLOCKED)
    plain = make().act(robot, humans)
    assert step_in_sim(robot, humans, plain).collision[0]
    shield = Shielded(make(), ENV)
    safe = shield.act(robot, humans)
    events = step_in_sim(robot, humans, safe)
    assert not events.collision[0] and not events.discomfort[0]
    assert shield.last_choice[0] != 0 and shield.last_tier[0] == 1
    assert np.linalg.norm(safe[0]) <= robot[0, 7] + 1e-12
    stats = shield.stats()
    assert (stats["decisions"], stats["overrides"], stats["override_fraction"]) == (1, 1, 1.0)


def test_q_shield_takes_the_best_q_among_accepted():
    robot, humans = scene(BLOCKED)
    policy = q_policy()
    shield = Shielded(policy, ENV)
    velocity = shield.act(robot, humans)
    q = policy.last_plan.q[0].double().numpy()
    candidates = robot_frame_velocities(np.arange(NUM_ACTIONS), np.repeat(robot, NUM_ACTIONS, 0))
    steps = shield.config.horizon_steps
    clearance = sweep_clearance(
        robot,
        candidates[None],
        predict_humans(humans, steps, ENV.time_step),
        humans[..., 4],
        steps * ENV.time_step,
    )[0]
    accepted = (clearance >= np.minimum(ENV.d_safe, current_gap(robot, humans)) - 1e-9).all(-1)
    assert accepted.any() and not accepted[policy.last_decision.action[0]]
    best = int(np.where(accepted, q, -np.inf).argmax())
    np.testing.assert_allclose(velocity[0], candidates[best], atol=1e-12)
    assert shield.last_choice[0] == best + 1


@pytest.mark.parametrize("kinematics", ["holonomic", "unicycle"])
def test_value_shield_ranks_with_the_world_frame_lookahead(kinematics):
    # a human crossing from the right: the one-step lookahead heads up (safe for one step), into
    # the point where they meet after 1 s
    env = EnvConfig(kinematics=kinematics)
    robot, humans = scene(((1.0, -3.0, -1.0, 0.0), (4.0, 4.0, 0.0, 0.0)))
    policy = ValueLookaheadPolicy(GoalValueNet(), env, RewardConfig(), gamma=GAMMA)
    shield = Shielded(policy, env, ShieldConfig(horizon_steps=4))
    velocity = shield.act(robot, humans)
    values = policy.lookahead_values(robot, humans)[0].double().numpy()
    candidates, _ = action_velocities(
        np.arange(NUM_ACTIONS), np.repeat(robot[:, 8], NUM_ACTIONS), kinematics=kinematics
    )
    clearance = sweep_clearance(
        robot, candidates[None], predict_humans(humans, 4, ENV.time_step), humans[..., 4], 1.0
    )[0]
    accepted = (clearance >= np.minimum(ENV.d_safe, current_gap(robot, humans)) - 1e-9).all(-1)
    assert not accepted[policy.last_decision.action[0]] and accepted.any()
    best = int(np.where(accepted, values, -np.inf).argmax())
    np.testing.assert_allclose(velocity[0], candidates[best], atol=1e-12)


def test_safe_velocity_passes_through_unchanged():
    robot, humans = scene(((3.0, 3.0, 0.0, 0.0), (-3.0, 2.0, 0.5, 0.0)))
    for make in (lambda: OrcaPolicy(ENV), StraightToGoal, q_policy, value_policy):
        plain, shield = make(), Shielded(make(), ENV)
        np.testing.assert_array_equal(shield.act(robot, humans), plain.act(robot, humans))
        assert shield.last_choice.tolist() == [0] and shield.stats()["overrides"] == 0


def test_live_rows_only_and_stats_reset():
    robot, humans = scene(BLOCKED, b=3)
    shield = Shielded(StraightToGoal(), ENV)
    out = shield.act(robot, humans, live=np.array([True, False, True]))
    np.testing.assert_array_equal(out[1], [0.0, 0.0])
    assert shield.last_choice[1] == -1 and shield.last_tier[1] == 0
    stats = shield.stats()
    assert stats["decisions"] == 2 and stats["overrides"] == 2 and stats["calls"] == 1
    assert sum(stats[t] for t in TIERS) == 2
    shield.reset_stats()
    assert shield.stats()["decisions"] == 0 and math.isnan(shield.stats()["override_fraction"])


def test_batched_equals_one_at_a_time():
    rng = np.random.default_rng(3)
    robot, humans = scene(BLOCKED, b=6)
    humans[:, 0, :2] += rng.uniform(-0.5, 0.5, (6, 2))
    humans[:, 0, 2:4] = rng.uniform(-1.0, 1.0, (6, 2))
    shield = Shielded(OrcaPolicy(ENV), ENV)
    batched = shield.act(robot, humans)
    for i in range(6):
        np.testing.assert_array_equal(batched[i], shield.act(robot[i : i + 1], humans[i : i + 1])[0])


# ---- invariants over random scenes -----------------------------------------------------------

human = st.tuples(st.floats(-3.0, 3.0), st.floats(-3.0, 3.0), speed, speed)


@settings(max_examples=40, deadline=None)
@given(
    st.lists(human, min_size=1, max_size=8),
    st.tuples(st.floats(-1.0, 1.0), st.floats(-3.0, 1.0)),
    st.integers(1, 8),
    st.floats(0.0, 0.3),
    st.sampled_from(["orca", "straight", "q", "value"]),
)
def test_random_scenes_finite_below_v_pref_and_never_rejected(humans, start, steps, margin, which):
    robot, h = scene(tuple(humans), robot=start)
    make = {
        "orca": lambda: OrcaPolicy(ENV),
        "straight": StraightToGoal,
        "q": q_policy,
        "value": value_policy,
    }[which]
    shield = Shielded(make(), ENV, ShieldConfig(horizon_steps=steps, margin=margin))
    velocity = shield.act(robot, h)
    assert np.isfinite(velocity).all()
    assert np.linalg.norm(velocity, axis=-1).max() <= robot[0, 7] + 1e-9
    # never a rejected action while an accepted one exists (first test, then the second)
    own = make().act(robot, h)
    if np.linalg.norm(own) > 1.0 + 1e-9:  # the shield caps the policy's own at v_pref = 1
        own /= np.linalg.norm(own)
    if which == "q":
        actions = robot_frame_velocities(np.arange(NUM_ACTIONS), np.repeat(robot, NUM_ACTIONS, 0))
    elif which == "value":
        actions, _ = action_velocities(np.arange(NUM_ACTIONS), np.repeat(robot[:, 8], NUM_ACTIONS))
    else:
        actions = action_table(1.0)[:, :1] * np.stack(
            [np.cos(action_table(1.0)[:, 1]), np.sin(action_table(1.0)[:, 1])], -1
        )
    candidates = np.concatenate([own, actions])[None]
    np.testing.assert_allclose(velocity[0], candidates[0, shield.last_choice[0]], atol=1e-12)
    clearance = sweep_clearance(
        robot, candidates, predict_humans(h, steps, ENV.time_step), h[..., 4], steps * ENV.time_step
    )[0]
    current = current_gap(robot, h)
    chosen = clearance[shield.last_choice[0]]
    for tier, distance in enumerate((ENV.d_safe + margin, margin), 1):
        passes = (clearance >= np.minimum(distance, current) - 1e-9).all(-1)
        if passes.any():
            assert shield.last_tier[0] == tier
            assert (chosen >= np.minimum(distance, current) - 1e-9).all()
            break
    else:
        assert shield.last_tier[0] == 3
        assert chosen.min() >= clearance.min(-1).max() - 1e-9


def test_degenerate_scene_stays_finite():
    # a human on top of the robot, one standing on its goal, no velocities anywhere
    robot, humans = scene(((0.0, -4.0, 0.0, 0.0), (0.0, 4.0, 0.0, 0.0)))
    for make in (lambda: OrcaPolicy(ENV), StraightToGoal, q_policy, value_policy):
        velocity = Shielded(make(), ENV).act(robot, humans)
        assert np.isfinite(velocity).all() and np.linalg.norm(velocity) <= 1.0 + 1e-9


def test_nan_velocity_of_the_policy_is_never_passed_on():
    class Broken(StraightToGoal):
        def act(self, robot, humans, live=None):
            return np.full((len(robot), 2), np.nan)

    robot, humans = scene(BLOCKED)
    shield = Shielded(Broken(), ENV)
    velocity = shield.act(robot, humans)
    assert np.isfinite(velocity).all() and shield.last_choice[0] != 0


# ---- a crowd ---------------------------------------------------------------------------------


def test_shielded_orca_collides_less_on_200_crowds():
    config = scenario_config("general_dense")
    plain = compute_metrics(run_episodes(OrcaPolicy(config), config, 200))
    shield = Shielded(OrcaPolicy(config), config)
    shielded = compute_metrics(run_episodes(shield, config, 200))
    assert shielded["collision_rate"] < plain["collision_rate"]
    assert shielded["collision_rate_ci"][1] < plain["collision_rate_ci"][0]  # intervals apart
    assert 0.0 < shield.stats()["override_fraction"] < 1.0


def test_cli_evaluate_with_shield(tmp_path, capsys):
    from mibe_lab.cli import main

    out = tmp_path / "m.json"
    assert (
        main(
            [
                "evaluate",
                "--episodes",
                "4",
                "--phase",
                "val",
                "--shield",
                "--shield-horizon",
                "2",
                "--json",
                str(out),
            ]
        )
        == 0
    )
    assert "horizon_steps=2" in capsys.readouterr().out
    stored = json.loads(out.read_text())
    assert stored["shield"]["horizon_steps"] == 2 and stored["shield_stats"]["decisions"] > 0
    assert main(["evaluate", "--episodes", "4", "--shield-margin", "0.1"]) == 2  # needs --shield


# ---- the notebook's exercise checkers --------------------------------------------------------


def test_checkers_pass_solutions_and_explain_mistakes(capsys):
    def stub(*args):
        raise NotImplementedError

    assert not check_swept_clearance(stub) and "not implemented" in capsys.readouterr().out
    assert check_swept_clearance(solutions.swept_clearance)
    assert not check_swept_clearance(lambda *a: solutions.swept_clearance(*a) + a[4])
    assert "subtract radius_sum" in capsys.readouterr().out
    assert not check_shield_choice(stub)
    assert check_shield_choice(solutions.shield_choice)

    def ignores_the_gap_rule(clearance, current, ranking, distances):
        return solutions.shield_choice(clearance, np.full_like(current, np.inf), ranking, distances)

    capsys.readouterr()
    assert not check_shield_choice(ignores_the_gap_rule)
    assert "min(m, current)" in capsys.readouterr().out


def test_choice_margin_compares_the_candidates_that_passed():
    """Hand-computed: the own velocity (0) fails, candidates 1 and 2 pass with rankings 0.7 and 0.4,
    candidate 3 fails with a better ranking; the choice is 1, by 0.3. Where the own velocity
    passes there is no ranking to compare (inf)."""
    from mibe_lab.policies.shield import choice_margin, choose

    clearance = np.array([[[-0.1], [0.5], [0.6], [-0.2]], [[0.5], [0.5], [0.6], [0.7]]])
    current = np.array([[1.0], [1.0]])
    ranking = np.array([[np.inf, 0.7, 0.4, 0.9], [np.inf, 0.7, 0.4, 0.9]])
    distances = (0.2, 0.0)
    choice, tier = choose(clearance, current, ranking, distances)
    assert choice.tolist() == [1, 0] and tier.tolist() == [1, 1]
    margin = choice_margin(clearance, current, ranking, distances, choice, tier)
    assert margin[0] == pytest.approx(0.3) and np.isinf(margin[1])


def test_a_scene_takes_its_chosen_shield_setting_else_the_default(monkeypatch):
    from mibe_lab.config import shield as shield_settings
    from mibe_lab.config import shield_config

    monkeypatch.setitem(shield_settings.SHIELD_SETTINGS, "dense", {"horizon_steps": 8, "fallback": "latest"})
    assert shield_config("dense") == ShieldConfig(horizon_steps=8, fallback="latest")
    assert shield_config("eth") == ShieldConfig()
