"""Eq. 25 tree search on toy Q functions and toy predictors, checked by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from mibe_lab.config import EnvConfig, RewardConfig
from mibe_lab.inductive_bias.tree_search import plan
from mibe_lab.nets.base import featurize
from mibe_lab.policies.adapters import environment_reward_fn, network_q_fn
from mibe_lab.sim.actions import NUM_ACTIONS, action_table, next_robot

DT = 0.25
GAMMA_BAR = 0.9
SLOW, FAST = 1, 65  # robot-centric: speed 0.129 / 1.0 m/s straight at the goal


def robot_at_rest(b=1):
    """Robots at (0, -4) at rest, goal (0, 4), float32 ``(b, 9)``."""
    return torch.tensor([[0.0, -4.0, 0.0, 0.0, 0.3, 0.0, 4.0, 1.0, math.pi / 2]]).repeat(b, 1)


def far_human(b=1):
    return torch.tensor([[[5.0, 5.0, 0.0, 0.0, 0.3]]]).repeat(b, 1, 1)


def constant_velocity(humans, mask=None):
    nxt = humans.clone()
    nxt[..., :2] += DT * humans[..., 2:4]
    return nxt


# Hand Q table, keyed by the move that led to the node (read off the robot's speed):
#   root (at rest): Q[SLOW] = 0.6, Q[FAST] = 0.5
#   after FAST:     Q[FAST] = 1.0, Q[SLOW] = 0.0
#   after SLOW:     Q[FAST] = 0.0, Q[SLOW] = 0.2
# every other action -1, so the top-2 is always {SLOW, FAST}.
ROWS = {"root": {SLOW: 0.6, FAST: 0.5}, "fast": {FAST: 1.0, SLOW: 0.0}, "slow": {FAST: 0.0, SLOW: 0.2}}


def hand_q_fn(robot, humans, mask, hidden):
    speed = robot[:, 2:4].norm(dim=-1)
    q = torch.full((robot.shape[0], NUM_ACTIONS), -1.0)
    for name, rows in (
        ("root", speed < 0.05),
        ("slow", (speed > 0.05) & (speed < 0.5)),
        ("fast", speed > 0.5),
    ):
        for a, v in ROWS[name].items():
            q[rows, a] = v
    return q, hidden


def hand_reward_fn(terminal_fast=False):
    """r = 0.1 for a FAST step, 0.3 for a SLOW one; optionally FAST ends the episode."""

    def reward_fn(robot, humans, next_robot, next_humans, mask):
        fast = next_robot[:, 2:4].norm(dim=-1) > 0.5
        r = torch.where(fast, 0.1, 0.3)
        return r, fast & terminal_fast

    return reward_fn


def hand_plan(depth, blend="paper", terminal_fast=False):
    return plan(
        hand_q_fn,
        constant_velocity,
        hand_reward_fn(terminal_fast),
        robot_at_rest(),
        far_human(),
        width=2,
        depth=depth,
        gamma_bar=GAMMA_BAR,
        dt=DT,
        blend=blend,
    )


def test_hand_computed_width_2_depth_2():
    # leaves: max Q after FAST = 1.0, after SLOW = 0.2
    # Q^2(FAST) = 0.5 / 2 + 1/2 * (0.1 + 0.9 * 1.0) = 0.25 + 0.5  = 0.75
    # Q^2(SLOW) = 0.6 / 2 + 1/2 * (0.3 + 0.9 * 0.2) = 0.30 + 0.24 = 0.54
    result = hand_plan(2)
    assert result.action.item() == FAST  # plain argmax Q would take SLOW
    assert result.q[0, FAST].item() == pytest.approx(0.75)
    assert result.q[0, SLOW].item() == pytest.approx(0.54)
    assert result.value.item() == pytest.approx(0.75)
    others = torch.ones(NUM_ACTIONS, dtype=torch.bool)
    others[[SLOW, FAST]] = False
    assert torch.equal(result.q[0, others], result.root_q[0, others])  # not expanded: plain Q
    assert result.root_q[0, SLOW].item() == pytest.approx(0.6)


def test_hand_computed_depth_3_paper_and_half():
    # level 1 (d = 2), leaves as above:
    #   after FAST: Q^2(FAST) = 1.0/2 + 1/2 (0.1 + 0.9 * 1.0) = 1.0;  Q^2(SLOW) = 0 + 1/2 (0.3 + 0.18) = 0.24
    #   after SLOW: Q^2(FAST) = 0   + 1/2 (0.1 + 0.9)       = 0.5;  Q^2(SLOW) = 0.1 + 0.24          = 0.34
    #   values: V(after FAST) = 1.0, V(after SLOW) = 0.5 (halves agree at d = 2)
    # root (d = 3), paper: Q^3(FAST) = 0.5/3 + 2/3 (0.1 + 0.9 * 1.0) = 0.8333
    #                      Q^3(SLOW) = 0.6/3 + 2/3 (0.3 + 0.9 * 0.5) = 0.7
    # root, half:          (0.5 + 0.1 + 0.9) / 2 = 0.75 ; (0.6 + 0.3 + 0.45) / 2 = 0.675
    paper, half = hand_plan(3, "paper"), hand_plan(3, "half")
    assert paper.q[0, FAST].item() == pytest.approx(0.5 / 3 + 2 / 3, abs=1e-6)
    assert paper.q[0, SLOW].item() == pytest.approx(0.7, abs=1e-6)
    assert half.q[0, FAST].item() == pytest.approx(0.75, abs=1e-6)
    assert half.q[0, SLOW].item() == pytest.approx(0.675, abs=1e-6)
    level1 = paper.tree[1]
    by_action = dict(zip(level1.action[0].tolist(), level1.value[0].tolist(), strict=True))
    assert by_action[FAST] == pytest.approx(1.0) and by_action[SLOW] == pytest.approx(0.5)


def test_terminal_children_do_not_bootstrap():
    # FAST now ends the episode: Q^2(FAST) = 0.5/2 + 1/2 * 0.1 = 0.3 < Q^2(SLOW) = 0.54
    result = hand_plan(2, terminal_fast=True)
    assert result.q[0, FAST].item() == pytest.approx(0.3)
    assert result.action.item() == SLOW
    assert result.tree[1].terminal[0].tolist() == [False, True]  # children in top-Q order

    def nan_after_fast(robot, humans, mask, hidden):  # whatever lies beyond a terminal node is unused
        q, hidden = hand_q_fn(robot, humans, mask, hidden)
        return torch.where(robot[:, 2:4].norm(dim=-1, keepdim=True) > 0.5, float("nan"), q), hidden

    result = plan(
        nan_after_fast,
        constant_velocity,
        hand_reward_fn(True),
        robot_at_rest(),
        far_human(),
        width=2,
        depth=3,
        gamma_bar=GAMMA_BAR,
        dt=DT,
    )
    assert result.q[0, FAST].item() == pytest.approx(0.5 / 3 + 2 / 3 * 0.1)


def random_q_fn(seed=0, n_features=6 + 7):
    """A smooth state-dependent toy Q: a fixed random map of robot-centric features."""
    g = torch.Generator().manual_seed(seed)
    weight = torch.randn(n_features, NUM_ACTIONS, generator=g)

    def q_fn(robot, humans, mask, hidden):
        f = featurize(robot, humans, mask)
        x = torch.cat([f.robot, f.humans.mean(1)], -1)
        return torch.tanh(x @ weight), hidden

    return q_fn


def random_scene(b, n, seed=0):
    g = np.random.default_rng(seed)
    robot = np.zeros((b, 9), np.float32)
    robot[:, :2] = g.uniform(-3, 3, (b, 2))
    robot[:, 2:4] = g.uniform(-0.7, 0.7, (b, 2))
    robot[:, 4], robot[:, 7] = 0.3, 1.0
    robot[:, 5:7] = g.uniform(-4, 4, (b, 2))
    robot[:, 8] = g.uniform(-math.pi, math.pi, b)
    humans = np.zeros((b, n, 5), np.float32)
    humans[..., :2] = g.uniform(-3, 3, (b, n, 2))
    humans[..., 2:4] = g.uniform(-1, 1, (b, n, 2))
    humans[..., 4] = 0.3
    return torch.from_numpy(robot), torch.from_numpy(humans)


@pytest.mark.parametrize(("width", "depth"), [(1, 1), (2, 1), (5, 1), (1, 4)])
def test_depth_one_and_width_one_are_argmax_q(width, depth):
    robot, humans = random_scene(5, 3)
    q_fn = random_q_fn()
    reward_fn = environment_reward_fn(RewardConfig(), EnvConfig())
    result = plan(
        q_fn, constant_velocity, reward_fn, robot, humans, width=width, depth=depth, gamma_bar=GAMMA_BAR
    )
    assert torch.equal(result.action, q_fn(robot, humans, None, None)[0].argmax(-1))
    if depth == 1:
        assert torch.equal(result.q, result.root_q) and len(result.tree) == 1


def test_batched_equals_one_at_a_time():
    robot, humans = random_scene(6, 3, seed=1)
    mask = torch.ones(6, 3, dtype=torch.bool)
    mask[2, 1] = mask[4, 0] = False
    q_fn = random_q_fn(seed=2)
    reward_fn = environment_reward_fn(RewardConfig(), EnvConfig())
    kwargs = dict(width=3, depth=3, gamma_bar=GAMMA_BAR)
    batched = plan(q_fn, constant_velocity, reward_fn, robot, humans, mask=mask, **kwargs)
    for i in range(6):
        one = plan(
            q_fn,
            constant_velocity,
            reward_fn,
            robot[i : i + 1],
            humans[i : i + 1],
            mask=mask[i : i + 1],
            **kwargs,
        )
        assert one.action.item() == batched.action[i].item()
        torch.testing.assert_close(one.q[0], batched.q[i], atol=1e-6, rtol=1e-6)
    assert not torch.equal(batched.q, batched.root_q)  # the search did change values


def test_one_predictor_and_one_q_call_per_level():
    b, n, width, depth = 4, 3, 2, 5
    robot, humans = random_scene(b, n)
    calls = {"predictor": [], "q": [], "reward": []}

    def predictor(h, mask=None):
        calls["predictor"].append(tuple(h.shape))
        return constant_velocity(h)

    base_q, base_r = random_q_fn(), environment_reward_fn(RewardConfig(), EnvConfig())

    def q_fn(*args):
        calls["q"].append(args[0].shape[0])
        return base_q(*args)

    def reward_fn(*args):
        calls["reward"].append(args[0].shape[0])
        return base_r(*args)

    plan(q_fn, predictor, reward_fn, robot, humans, width=width, depth=depth, gamma_bar=GAMMA_BAR)
    assert calls["predictor"] == [(b, n, 5)] * (depth - 1)  # shared by every branch of a level
    assert calls["q"] == [b * width**lv for lv in range(depth)]  # 4, 8, 16, 32, 64
    assert calls["reward"] == [sum(b * width**lv for lv in range(1, depth))]  # every edge at once


def test_hidden_state_is_carried_down_the_tree():
    # toy memory: h' = h + py of the node processed; Q reads the memory so branches differ
    b, n, width, depth, size = 3, 2, 2, 4, 2
    robot, humans = random_scene(b, n, seed=3)
    seen = []

    def q_fn(r, h, mask, hidden):
        hidden = torch.zeros(r.shape[0], n + 1, size) if hidden is None else hidden
        seen.append((hidden.clone(), r[:, 1].clone()))
        q = torch.sin(torch.arange(NUM_ACTIONS) * (1.0 + hidden[:, :1, 0]) + r[:, :1])
        return q, hidden + r[:, 1, None, None]

    start = torch.randn(b, n + 1, size)
    result = plan(
        q_fn,
        constant_velocity,
        hand_reward_fn(),
        robot,
        humans,
        width=width,
        depth=depth,
        gamma_bar=GAMMA_BAR,
        hidden=start,
    )
    assert torch.equal(seen[0][0], start)
    torch.testing.assert_close(result.hidden_after_root, start + robot[:, 1, None, None])
    for level in range(1, depth):
        (hidden, _), (parent_hidden, parent_py) = seen[level], seen[level - 1]
        parent = torch.arange(hidden.shape[0]) // width
        torch.testing.assert_close(hidden, parent_hidden[parent] + parent_py[parent, None, None])


def test_the_tree_moves_the_robot_by_the_one_action_model():
    """The planner expands robot-centric actions with ``sim.actions.next_robot``: heading 0 of the
    robot-centric frame points at the goal."""
    goal = robot_at_rest()
    moved = next_robot(goal, torch.tensor([FAST]), DT, frame="robot")
    assert moved[0, :4].tolist() == pytest.approx([0.0, -3.75, 0.0, 1.0], abs=1e-6)


def test_tree_levels_describe_the_search():
    robot, humans = random_scene(2, 3)
    result = plan(
        random_q_fn(),
        constant_velocity,
        environment_reward_fn(RewardConfig(), EnvConfig()),
        robot,
        humans,
        width=3,
        depth=3,
        gamma_bar=GAMMA_BAR,
    )
    assert [lv.robot.shape[1] for lv in result.tree] == [1, 3, 9]
    level1, level2 = result.tree[1], result.tree[2]
    assert level2.parent[0].tolist() == [0, 0, 0, 1, 1, 1, 2, 2, 2]
    top = result.root_q.topk(3, -1).indices
    assert torch.equal(level1.action, top)
    torch.testing.assert_close(result.q.gather(1, top), level1.q)
    torch.testing.assert_close(result.tree[0].value[:, 0], result.value)
    bare = plan(
        random_q_fn(),
        constant_velocity,
        environment_reward_fn(RewardConfig(), EnvConfig()),
        robot,
        humans,
        width=3,
        depth=3,
        gamma_bar=GAMMA_BAR,
        keep_tree=False,
    )
    assert bare.tree == () and torch.equal(bare.q, result.q)


class ToyQNet(torch.nn.Module):
    """Contract Q net: Q(s, a) = -(distance to the goal after action a), robot-centric."""

    kind, recurrent = "q", False

    def q_values(self, robot, humans, mask=None, hidden=None):
        from mibe_lab.sim.actions import action_table

        table = torch.as_tensor(action_table(1.0), dtype=torch.float32)
        dg = robot[..., :1]
        dx = dg - table[:, 0] * torch.cos(table[:, 1]) * DT
        dy = table[:, 0] * torch.sin(table[:, 1]) * DT
        return -torch.sqrt(dx**2 + dy**2), None


def test_network_q_fn_wraps_a_contract_network():
    robot, humans = robot_at_rest(2), far_human(2)
    q, hidden = network_q_fn(ToyQNet())(robot, humans, None, None)
    assert q.shape == (2, NUM_ACTIONS) and hidden is None
    assert q.argmax(-1).tolist() == [FAST, FAST]
    with pytest.raises(ValueError, match="Q network"):
        network_q_fn(type("V", (), {"kind": "value"})())


def test_invalid_arguments():
    robot, humans = robot_at_rest(), far_human()
    for kwargs in (dict(width=0, depth=2), dict(width=2, depth=0), dict(width=2, depth=2, blend="x")):
        kwargs = {"gamma_bar": GAMMA_BAR, **kwargs}
        with pytest.raises(ValueError):
            plan(hand_q_fn, constant_velocity, hand_reward_fn(), robot, humans, **kwargs)


def test_the_planner_moves_the_robot_as_the_shipped_results_were_computed():
    """Regression: computing the goal angle from contiguous differences instead of the strided
    ``robot[:, 5:7] - robot[:, 0:2]`` moved the planned robot by an ulp (torch's vectorised and
    scalar ``atan2`` differ in the last bit) and changed a shipped test episode."""
    robot, _ = random_scene(500, 1, seed=3)
    g = np.random.default_rng(0)
    actions = torch.tensor(g.integers(0, NUM_ACTIONS, 500))
    moved = next_robot(robot, actions, DT, frame="robot")
    table = torch.as_tensor(action_table(1.0), dtype=torch.float32)
    to_goal = robot[:, 5:7] - robot[:, 0:2]
    heading = table[actions, 1] + torch.atan2(to_goal[:, 1], to_goal[:, 0])
    velocity = (table[actions, 0] * robot[:, 7])[:, None] * torch.stack(
        [torch.cos(heading), torch.sin(heading)], -1
    )
    assert torch.equal(moved[:, 2:4], velocity)
    assert torch.equal(moved[:, :2], robot[:, :2] + velocity * DT)


def test_margin_is_the_nearest_comparison_of_the_search():
    """Hand-computed: depth 1 compares Q[SLOW] = 0.6 with Q[FAST] = 0.5; depth 2 the blended
    0.75 with 0.54 at the root, and the cut of the top-2 (0.5 against -1) where it expanded."""
    assert hand_plan(1).margin.item() == pytest.approx(0.1)
    assert hand_plan(2).margin.item() == pytest.approx(0.75 - 0.54)


def test_decision_margin_of_exact_and_near_ties():
    from mibe_lab.inductive_bias.tree_search import decision_margin

    scores = torch.tensor([[1.0, 1.0, 0.25], [0.5, 0.5 - 1e-6, 0.0], [2.0, 2.0, 2.0], [3.0, -1.0, 1.0]])
    got = decision_margin(scores)
    # an exact tie goes to the lowest index on every CPU: measured against the next value below
    assert got[0].item() == 0.75 and got[1].item() == pytest.approx(1e-6, rel=0.05)  # float32 steps at 0.5
    assert math.isinf(got[2].item()) and got[3].item() == 2.0


def test_a_heading_on_its_wrap_is_a_near_tie():
    """A robot facing straight away from its goal sits on the +-pi jump of its heading feature."""
    robot = robot_at_rest()
    robot[0, 8] = -math.pi / 2  # goal straight ahead (+y), facing -y
    result = plan(
        hand_q_fn,
        constant_velocity,
        hand_reward_fn(),
        robot,
        far_human(),
        width=2,
        depth=1,
        gamma_bar=GAMMA_BAR,
        dt=DT,
    )
    assert result.margin.item() == pytest.approx(0.0, abs=1e-6)
