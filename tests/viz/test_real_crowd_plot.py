"""The real-crowd pictures draw, and name bad input."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import pytest  # noqa: E402
from matplotlib import pyplot as plt  # noqa: E402

from mibe_lab.viz import real_crowd_plot as rcp  # noqa: E402


def test_the_real_crowd_pictures_draw_and_name_bad_input():
    fig = rcp.plot_tracks("zara1", 100)
    view, numbers = rcp.real_episode_view("zara1", 0, "orca", "replay", 2.0)
    assert numbers["seen"] <= numbers["in_range"] <= numbers["present"]
    assert "pedestrians on the scene" in rcp.caption(numbers)
    episode = rcp.real_episode("zara1", 0, "orca", "replay")
    comparison = rcp.plot_real_comparison({"orca": episode}, "zara1", "replay")
    for f in (fig, view, comparison):
        plt.close(f)
    with pytest.raises(ValueError, match="method='walk'"):
        rcp.real_episode("zara1", 0, "walk", "replay")
