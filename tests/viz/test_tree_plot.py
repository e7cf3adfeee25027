import matplotlib

matplotlib.use("Agg")

import ipywidgets as widgets  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
import torch  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from mibe_lab.config import NetConfig, PlanConfig, RewardConfig, TrainConfig, scenario_config  # noqa: E402
from mibe_lab.inductive_bias.tree_search import plan  # noqa: E402
from mibe_lab.nets import MIBE, ConstantVelocityPredictor  # noqa: E402
from mibe_lab.policies.learned import QPlanningPolicy  # noqa: E402
from mibe_lab.sim.actions import speeds  # noqa: E402
from mibe_lab.sim.crowd import CrowdSim  # noqa: E402
from mibe_lab.viz import planning_plot as P  # noqa: E402
from mibe_lab.viz import q_plot as Q  # noqa: E402
from mibe_lab.viz import tree_plot as T  # noqa: E402

CONFIG = scenario_config("general_dense")


@pytest.fixture(scope="module")
def policy():
    torch.manual_seed(0)
    net = MIBE(NetConfig(embed_dim=16, hidden_dim=16, gat_layers=1)).eval()
    return QPlanningPolicy(
        net,
        ConstantVelocityPredictor(dt=CONFIG.time_step),
        CONFIG,
        RewardConfig(),
        PlanConfig(width=2, depth=3),
        gamma=TrainConfig.gamma,
    )


@pytest.fixture(scope="module")
def scenes():
    sim = CrowdSim(CONFIG, 2)
    sim.reset([2_000_000, 2_000_001])
    for _ in range(6):
        sim.step(np.array([[0.0, 0.7], [0.2, 0.7]]))
    return sim.robot.copy(), sim.humans.copy()


def _plan(policy, scenes, width, depth, keep_tree=True):
    robot, humans = (torch.as_tensor(x, dtype=torch.float32) for x in scenes)
    return plan(
        policy.q_fn,
        policy.predictor,
        policy.reward_fn,
        robot,
        humans,
        width=width,
        depth=depth,
        gamma_bar=policy.gamma_bar,
        keep_tree=keep_tree,
    )


def _by_gid(ax, gid):
    return [a for a in (*ax.collections, *ax.lines, *ax.patches) if a.get_gid() == gid]


def test_tree_size():
    assert T.tree_size(2, 5) == 31 and T.tree_size(3, 3) == 13 and T.tree_size(4, 1) == 1


def test_action_label_and_speed_heading():
    assert T.action_label(0) == "stop"
    assert T.action_label(65) == f"{speeds()[4]:.2f} m/s +0°"  # fastest, straight at the goal
    assert T.action_speed_heading(1 + 16 + 4) == pytest.approx((speeds()[1], 90.0))
    assert T.action_speed_heading(1 + 12) == pytest.approx((speeds()[0], -90.0))
    assert T.action_label(1 + 3, v_pref=2.0).startswith(f"{2 * speeds()[0]:.2f} m/s +67.5")


@pytest.mark.parametrize("width, depth", [(2, 3), (3, 3), (2, 1)])
def test_plot_tree_draws_every_node_and_the_chosen_path(policy, scenes, width, depth):
    result = _plan(policy, scenes, width, depth)
    for env in (0, 1):
        ax = T.plot_tree(result, env)
        (nodes,) = _by_gid(ax, "tree_nodes")
        assert len(nodes.get_offsets()) == T.tree_size(width, depth)
        path = T.chosen_path(result, env)
        assert len(path) == depth and path[0] == 0
        levels = result.tree
        if depth > 1:
            # the first edge of the highlighted path is the planner's action
            assert levels[1].action[env, path[1]].item() == result.action[env].item()
            # every later step takes the best child of the previous node
            for lv in range(1, depth):
                children = np.arange(path[lv - 1] * width, (path[lv - 1] + 1) * width)
                q = levels[lv].q[env].numpy()
                assert path[lv] == children[np.argmax(q[children])]
                assert levels[lv].parent[env, path[lv]].item() == path[lv - 1]
        (line,) = _by_gid(ax, "chosen_path")
        drawn = np.stack(line.get_data(), -1)
        np.testing.assert_allclose(drawn[:, 0], np.arange(depth))  # one vertex per level
        offsets = np.asarray(nodes.get_offsets())
        first = np.cumsum([0] + [width**lv for lv in range(depth)])[:-1]
        np.testing.assert_allclose(drawn, offsets[first + path])


def test_plot_tree_in_space_places_nodes_at_planned_positions(policy, scenes):
    width, depth = 2, 3
    result = _plan(policy, scenes, width, depth)
    ax = T.plot_tree_in_space(result, 1, window=None)
    (nodes,) = _by_gid(ax, "tree_nodes")
    expected = np.concatenate([lv.robot[1, :, :2].numpy() for lv in result.tree])
    np.testing.assert_allclose(nodes.get_offsets(), expected, rtol=1e-6)
    path = T.chosen_path(result, 1)
    (line,) = _by_gid(ax, "chosen_path")
    along = np.stack([result.tree[lv].robot[1, i, :2].numpy() for lv, i in enumerate(path)])
    np.testing.assert_allclose(np.stack(line.get_data(), -1), along, rtol=1e-6)
    n = scenes[1].shape[1]
    for lv in range(1, depth):
        circles = _by_gid(ax, f"predicted {lv}")
        assert len(circles) == n
        np.testing.assert_allclose([c.center for c in circles], result.tree[lv].humans[1, :, :2], rtol=1e-6)
    # the view is centred on the robot unless asked for the whole scene
    ax = T.plot_tree_in_space(result, 1, window=1.5)
    assert ax.get_xlim() == pytest.approx((scenes[0][1, 0] - 1.5, scenes[0][1, 0] + 1.5))


def test_plot_q_polar_lays_out_speed_by_heading():
    q = np.arange(81, dtype=float)
    ax = Q.plot_q_polar(q, chosen=5)
    mesh = ax.collections[0]
    values = np.asarray(mesh.get_array()).reshape(6, 16)
    np.testing.assert_allclose(values[0], 0.0)  # the stop disc
    np.testing.assert_allclose(values[1:], q[1:].reshape(5, 16))  # ring k, heading j
    with pytest.raises(ValueError, match="polar"):
        Q.plot_q_polar(q, ax=Figure().add_subplot())
    with pytest.raises(ValueError, match="81"):
        Q.q_grid(np.zeros(80))


def test_bad_inputs(policy, scenes):
    with pytest.raises(ValueError, match="keep_tree"):
        T.plot_tree(_plan(policy, scenes, 2, 3, keep_tree=False))
    with pytest.raises(IndexError, match="env_index"):
        T.chosen_path(_plan(policy, scenes, 2, 2), 2)
    with pytest.raises(TypeError, match="QPlanningPolicy"):
        P.planning_view("not a policy", scenes[0][0], scenes[1][0])


def test_planning_view_numbers_match_the_planner(policy, scenes):
    robot, humans = scenes[0][0], scenes[1][0]
    fig, drawn = P.planning_view(policy, robot, humans, width=3, depth=3, repeats=2)
    assert isinstance(fig, Figure) and len(fig.axes) >= 3
    result = _plan(policy, (robot[None], humans[None]), 3, 3)
    assert drawn["action"] == result.action.item()
    np.testing.assert_allclose(drawn["q"], result.q[0].numpy(), rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(drawn["root_q"], result.root_q[0].numpy(), rtol=1e-5, atol=1e-6)
    assert drawn["value"] == pytest.approx(drawn["q"][drawn["action"]], rel=1e-5)
    assert drawn["greedy_action"] == int(drawn["root_q"].argmax())
    assert (drawn["speed"], drawn["heading"]) == pytest.approx(T.action_speed_heading(drawn["action"]))
    assert drawn["latency_ms"] > 0 and drawn["nodes"] == 13
    # d = 1 is the argmax of the plain Q; parts work as well as a policy, and the policy is untouched
    _, greedy = P.planning_view((policy.net, policy.predictor), robot, humans, width=2, depth=1, repeats=1)
    assert greedy["action"] == greedy["greedy_action"] == drawn["greedy_action"]
    assert policy.plan_config == PlanConfig(width=2, depth=3) and policy.last_plan is None


def test_planning_explorer_has_sliders_over_w_and_d(policy, scenes):
    box = P.planning_explorer(policy, scenes[0][0], scenes[1][0], max_width=3, max_depth=3)
    assert isinstance(box, widgets.VBox)
    sliders = box.children[0].children
    assert [s.description for s in sliders] == ["w", "d"]
    assert (sliders[0].value, sliders[1].value) == (2, 3)
    sliders[1].value = 2  # re-renders without error


def test_terminal_steps_are_marked(policy):
    # a human standing just ahead of the robot: the fast straight action collides (a terminal step)
    robot = torch.tensor([[0.0, -4.0, 0.0, 0.0, 0.3, 0.0, 4.0, 1.0, np.pi / 2]])
    humans = torch.tensor([[[0.0, -3.2, 0.0, 0.0, 0.3], [4.0, 4.0, 0.0, 0.0, 0.3]]])

    def forward_first(robot_, humans_, mask_, hidden_):
        q = torch.zeros(robot_.shape[0], 81)
        q[:, 65], q[:, 66] = 1.0, 0.5  # 1 m/s at the goal, then 22.5 degrees to its left
        return q, hidden_

    result = plan(
        forward_first,
        policy.predictor,
        policy.reward_fn,
        robot,
        humans,
        width=2,
        depth=3,
        gamma_bar=policy.gamma_bar,
    )
    terminal = torch.cat([lv.terminal[0] for lv in result.tree]).numpy()
    assert terminal.any()
    for draw in (T.plot_tree, T.plot_tree_in_space):
        (marks,) = _by_gid(draw(result), "terminal_nodes")
        assert len(marks.get_offsets()) == terminal.sum()
