import pytest

from mibe_lab import settings
from mibe_lab.config import scenario_config
from mibe_lab.evaluate import compute_metrics, run_episodes
from mibe_lab.naming import checkpoint_path
from mibe_lab.policies import make_policy
from mibe_lab.viz.results_plot import ablation_explorer, ablation_view, plot_metric_bars

HAVE_MIBE = checkpoint_path("general_dense", "mibe").exists()


def _rows():
    config = scenario_config("general_dense")
    return {"orca": compute_metrics(run_episodes(make_policy("orca", config), config, 4))}


def test_metric_bars_one_panel_per_metric():
    fig = plot_metric_bars(_rows(), keys=("success_rate", "nav_time"), title="t")
    assert len(fig.axes) == 2 and fig.axes[1].get_xlabel() == "navigation time (s)"
    with pytest.raises(ValueError, match="unknown metrics"):
        plot_metric_bars(_rows(), keys=("speed",))
    with pytest.raises(ValueError, match="empty"):
        plot_metric_bars({})


def test_ablation_view_missing_network_names_it(tmp_path, monkeypatch):
    monkeypatch.setattr(settings, "DATA_DIR", tmp_path)
    with pytest.raises(FileNotFoundError, match="mibe_plain_position"):
        ablation_view("general_dense", network=False, reward=False, action=False)
    with pytest.raises(ValueError, match="case="):
        ablation_view("general_dense", True, True, True, case=-1)


@pytest.mark.skipif(not HAVE_MIBE, reason="no shipped MIBE checkpoint")
def test_ablation_view_runs_that_combination():
    table = {"mibe (greedy) = +Reward": {"success_rate": 0.5, "nav_time": 12.0}}
    fig, numbers = ablation_view("general_dense", True, True, False, case=1, table=table)
    assert numbers["name"] == "mibe" and numbers["planning"] is False
    assert numbers["row"] is table["mibe (greedy) = +Reward"]
    assert numbers["seed"] == 2_000_001 and numbers["outcome"] in ("success", "collision", "timeout")
    assert "Action off" in fig.axes[0].get_title()


@pytest.mark.skipif(not HAVE_MIBE, reason="no shipped MIBE checkpoint")
def test_ablation_explorer_updates_on_a_toggle():
    panel = ablation_explorer("general_dense")
    action = panel.children[0].children[2]
    assert action.description == "Action" and action.value is True
    assert panel.update()["planning"] is True
    action.value = False
    assert panel.update()["planning"] is False
