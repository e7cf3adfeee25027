import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.patches import Circle, Polygon  # noqa: E402

from mibe_lab.sim.orca import orca_half_planes, orca_velocities  # noqa: E402
from mibe_lab.viz.orca_explorer import orca_explorer, orca_view
from mibe_lab.viz.orca_plot import clip_polygon, orca_decision, plot_half_planes

# Agent 0 heads right at 1 m/s; agent 1 comes towards it, agent 2 crosses from below, agent 3 is
# out of range (neighbor_dist 10 m).
POS = np.array([[0.0, 0.0], [4.0, 0.3], [2.0, -3.0], [30.0, 0.0]])
VEL = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 0.8], [0.0, 0.0]])
RAD = np.full(4, 0.31)
PREF = np.array([1.0, 0.0])


def _det(d, w):
    return d[..., 0] * w[..., 1] - d[..., 1] * w[..., 0]


def test_clip_polygon():
    square = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    up = np.array([1.0, 0.0])  # keeps y >= 0 (left of +x)
    half = clip_polygon(square, np.zeros(2), up)
    assert half[:, 1].min() == 0 and np.isclose(np.ptp(half[:, 0]) * np.ptp(half[:, 1]), 2.0)
    assert len(clip_polygon(square, np.array([0.0, -5.0]), up)) == 4  # all kept
    assert clip_polygon(square, np.array([0.0, 5.0]), up).shape == (0, 2)  # nothing kept


def test_decision_is_the_library_result():
    d = orca_decision(POS, VEL, RAD, 0, PREF, 1.0)
    hp = orca_half_planes(POS, VEL, RAD, 0)
    for key in ("neighbors", "points", "directions"):
        np.testing.assert_array_equal(d[key], hp[key])
    assert list(d["neighbors"]) == [2, 1]  # closest first
    prefs = VEL.copy()
    prefs[0] = PREF
    new = orca_velocities(POS[None], VEL[None], prefs[None], RAD[None], np.ones((1, 4)))
    np.testing.assert_array_equal(d["new_velocity"], new[0, 0])
    assert d["feasible"] and np.all(_det(d["directions"], d["points"] - d["new_velocity"]) <= 1e-5)
    np.testing.assert_array_equal(orca_decision(POS, VEL, RAD, 0)["pref_velocity"], VEL[0])


def test_plot_draws_every_half_plane_and_the_permitted_region():
    drawn = plot_half_planes(POS, VEL, RAD, 0, PREF, 1.0)
    ax = drawn["ax"]
    labels = [line.get_label() for line in ax.get_lines()]
    assert labels.count("half-plane of 1") == 1 and labels.count("half-plane of 2") == 1
    assert not any("of 3" in label for label in labels)  # out of range: no line
    assert drawn["scene_ax"] is None and len(drawn["figure"].axes) == 1
    # Shaded forbidden sides: one polygon per line, all on the forbidden side.
    shades = [p for p in ax.patches if isinstance(p, Polygon) and p.get_label() != "permitted velocities"]
    assert len(shades) == 2
    for shade, p, d in zip(shades, drawn["points"], drawn["directions"], strict=True):
        assert np.all(_det(d, shade.get_xy() - p) <= 1e-9)
    # The permitted polygon lies in the disc, on every permitted side, and contains v_new.
    poly = drawn["permitted"]
    assert len(poly) >= 3 and np.all(np.linalg.norm(poly, axis=1) <= 1.0 + 1e-9)
    for p, d in zip(drawn["points"], drawn["directions"], strict=True):
        assert np.all(_det(d, poly - p) >= -1e-9)
    v = drawn["new_velocity"]
    assert np.linalg.norm(poly - v, axis=1).min() < 0.05 or _inside(poly, v)


def _inside(poly, v):
    edges = np.roll(poly, -1, axis=0) - poly
    return bool(np.all(_det(edges, v - poly) >= -1e-6))


def test_scene_panel_and_custom_labels():
    drawn = plot_half_planes(
        POS, VEL, RAD, 0, PREF, 1.0, show_scene=True, labels=["R", "1", "2", "3"], colors=["k", "r", "g", "b"]
    )
    assert len(drawn["figure"].axes) == 2
    circles = [p for p in drawn["scene_ax"].patches if isinstance(p, Circle)]
    assert len(circles) == 4 and np.allclose(circles[1].center, POS[1])
    assert "half-plane of 1" in [line.get_label() for line in drawn["ax"].get_lines()]
    assert "agent R" in drawn["ax"].get_title()


def test_infeasible_scene_is_flagged():
    # Four stationary neighbours overlapping the agent from every side: each line asks it to move
    # 0.2 m/s away from that neighbour, which no velocity can do at once.
    pos = np.array([[0.0, 0.0], [0.5, 0.0], [-0.5, 0.0], [0.0, 0.5], [0.0, -0.5]])
    drawn = plot_half_planes(pos, np.zeros((5, 2)), np.full(5, 0.3), 0, np.zeros(2), 1.0)
    assert not drawn["feasible"] and drawn["permitted"].shape == (0, 2)
    assert any("infeasible" in t.get_text() for t in drawn["ax"].texts)
    np.testing.assert_allclose(np.abs(drawn["points"]).max(axis=1), 0.2, atol=1e-6)


def test_view_moves_and_reaims_the_agent():
    fig, drawn = orca_view(POS, VEL, RAD, 0, x=-1.0, y=0.5, heading=90.0, speed=0.5, pref_velocity=PREF)
    np.testing.assert_allclose(drawn["positions"][0], [-1.0, 0.5])
    np.testing.assert_allclose(drawn["velocities"][0], [0.0, 0.5], atol=1e-12)
    np.testing.assert_array_equal(drawn["positions"][1:], POS[1:])  # the others stay put
    hp = orca_half_planes(drawn["positions"], drawn["velocities"], RAD, 0)
    np.testing.assert_array_equal(drawn["points"], hp["points"])
    assert fig is drawn["figure"] and len(fig.axes) == 2
    _, same = orca_view(POS, VEL, RAD, 0)  # no sliders moved: the scene as given
    np.testing.assert_array_equal(same["velocities"], VEL)


def test_explorer_builds_and_updates():
    box = orca_explorer(POS, VEL, RAD, 0, pref_velocity=PREF)
    sliders = box.children[0].children
    assert [s.description for s in sliders] == ["x (m)", "y (m)", "heading (deg)", "speed (m/s)"]
    assert sliders[0].value == 0.0 and sliders[3].value == 1.0
    sliders[0].value = 1.0  # triggers a redraw; must not raise


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(positions=np.zeros((4, 3))), "expected positions"),
        (dict(radii=np.zeros(3)), "expected positions"),
        (dict(agent=4), "agent must be an index"),
        (dict(colors=["k"]), "colors has 1 entries"),
        (dict(labels=["a", "b"]), "labels has 2 entries"),
    ],
)
def test_bad_inputs(kwargs, match):
    kw = dict(positions=POS, velocities=VEL, radii=RAD, agent=0) | kwargs
    with pytest.raises(ValueError, match=match):
        plot_half_planes(**kw)
