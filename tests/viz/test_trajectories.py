import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402

from mibe_lab.config import scenario_config  # noqa: E402
from mibe_lab.evaluate import run_episodes  # noqa: E402
from mibe_lab.policies import make_policy  # noqa: E402
from mibe_lab.viz.trajectories import (  # noqa: E402
    animate_episode,
    animation_html,
    circle_steps,
    episode_case,
    plot_comparison,
    plot_trajectory,
    save_gif,
    save_trajectory_png,
)

DT = scenario_config("general_dense").time_step


@pytest.fixture(scope="module")
def records():
    # Test seeds 0 and 1 of ORCA in general_dense: a collision at 3.75 s and a success at 10.75 s
    # in which humans turn at their goals.
    config = scenario_config("general_dense")
    recs = run_episodes(make_policy("orca", config), config, 2, record=True)
    assert any(recs.turning_points), "expected a turning point in the first two test episodes"
    return recs


@pytest.fixture(autouse=True)
def close_figures():
    yield
    plt.close("all")


def _with_turns(records):
    return next(i for i, tp in enumerate(records.turning_points) if tp)


def _markers(ax, marker):
    return [line for line in ax.lines if line.get_marker() == marker]


def test_circle_steps_whole_seconds_and_end():
    assert circle_steps(11, 0.25).tolist() == [0, 4, 8, 10]
    assert circle_steps(9, 0.25).tolist() == [0, 4, 8]
    assert circle_steps(31, 0.1).tolist() == [0, 10, 20, 30]  # no float drift at dt = 0.1


def test_plot_trajectory_draws_paper_style(records):
    i = _with_turns(records)
    robot, humans, turns = episode_case(records, i)
    ax = plot_trajectory(robot, humans, turns, dt=DT, label_every=4.0)
    steps = len(robot) - 1
    # whole seconds 0..floor(T dt), plus the last state when it is not on a whole second
    expected = int(np.floor(steps * DT + 1e-9)) + 1 + (not float(steps * DT).is_integer())
    circles = [p for p in ax.patches if isinstance(p, Circle)]
    n = humans.shape[1]
    assert len(circles) == expected * (n + 1)
    for gid in ["robot"] + [f"human {j}" for j in range(n)]:
        agent = [c for c in circles if c.get_gid() == gid]
        assert len(agent) == expected
        radius = robot[0, 4] if gid == "robot" else humans[0, int(gid.split()[1]), 4]
        assert all(c.get_radius() == pytest.approx(radius) for c in agent)
    robot_circles = [c for c in circles if c.get_gid() == "robot"]
    np.testing.assert_allclose(robot_circles[0].center, robot[0, :2])
    np.testing.assert_allclose(robot_circles[-1].center, robot[-1, :2])
    assert matplotlib.colors.to_hex(robot_circles[0].get_edgecolor()) == "#000000"
    # one pentagon per start, one square per turning point, one star for the goal
    assert len(_markers(ax, "p")) == n + 1
    squares = _markers(ax, "s")
    assert len(squares) == len(turns)
    np.testing.assert_allclose(squares[0].get_xydata()[0], turns[0][2:])
    assert len(_markers(ax, "*")) == 1
    texts = [t.get_text() for t in ax.texts]
    assert texts.count("4") == n + 1 and texts.count("8") == n + 1
    assert texts.count(f"{steps * DT:g}") == n + 1
    assert ax.get_xlabel() == "x (m)" and ax.get_ylabel() == "y (m)"
    assert ax.get_aspect() == 1.0
    lo, hi = ax.get_xlim()
    assert lo <= -5 and hi >= 5 and ax.get_ylim()[0] <= -5 and ax.get_ylim()[1] >= 5


def test_save_trajectory_png(records, tmp_path):
    path = save_trajectory_png(tmp_path / "figs" / "traj.png", *episode_case(records, 0), title="x")
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 1000
    assert [p.name for p in path.parent.iterdir()] == ["traj.png"]  # no temp file left


def test_plot_comparison_one_axes_per_case(records):
    cases = {
        "ORCA": episode_case(records, 1),
        "again": episode_case(records, 1),
        "short": episode_case(records, 0)[:2],
    }
    fig = plot_comparison(cases, ncols=2)
    assert len(fig.axes) == 3
    t_end = (len(records.robot_path[1]) - 1) * DT
    assert fig.axes[0].get_title() == f"ORCA: {t_end:g} s"
    assert fig.axes[2].get_title().startswith("short: ")


def test_animation_frames_html_and_gif(records, tmp_path):
    robot, humans, turns = episode_case(records, 0)  # the short episode keeps this fast
    anim = animate_episode(robot, humans, turns, dt=DT)
    assert len(list(anim.new_frame_seq())) == len(robot)
    html = animation_html(anim)
    assert isinstance(html, str) and "<script" in html
    assert html.count("data:image/png;base64") == len(robot)
    gif = save_gif(anim, tmp_path / "ep.gif")
    assert gif.read_bytes()[:6] in (b"GIF87a", b"GIF89a")


@pytest.mark.parametrize(
    "robot_shape, human_shape, bad",
    [
        ((5, 8), (5, 3, 5), "robot_path"),
        ((5, 9), (5, 3, 4), "human_path"),
        ((5, 9), (5, 5), "human_path"),
        ((5, 9), (6, 3, 5), "robot_path"),
    ],
)
def test_bad_shapes_raise(robot_shape, human_shape, bad):
    robot, humans = np.zeros(robot_shape), np.zeros(human_shape)
    for fn in (plot_trajectory, animate_episode):
        with pytest.raises(ValueError, match=bad) as err:
            fn(robot, humans)
        assert str(robot.shape if bad == "robot_path" else humans.shape) in str(err.value)


def test_bad_turning_point_raises(records):
    robot, humans, _ = episode_case(records, 0)
    with pytest.raises(ValueError, match="turning point"):
        plot_trajectory(robot, humans, [(3, humans.shape[1], 0.0, 0.0)])
