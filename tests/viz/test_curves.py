import csv

import matplotlib
import numpy as np
import pytest

from mibe_lab.viz.curves import plot_learning_curve, running_success


def _write_logs(run, episodes=30):
    run.mkdir()
    with (run / "train_log.csv").open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["episode", "outcome"])
        for k in range(1, episodes + 1):
            writer.writerow([k, "success" if k % 3 else "collision"])
    with (run / "val_log.csv").open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["episode", "success_rate"])
        writer.writerows([[10, 0.5], [20, 0.7]])


def test_running_success_by_hand():
    train = [
        {"episode": str(k), "outcome": o}
        for k, o in enumerate(["success", "collision", "success", "success"], 1)
    ]
    episodes, rate = running_success(train, window=2)
    assert list(episodes) == [2, 3, 4] and np.allclose(rate, [0.5, 0.5, 1.0])
    with pytest.raises(ValueError, match="window"):
        running_success(train, window=0)


def test_saving_a_curve_leaves_the_backend_alone(tmp_path):
    """Regression: saving a run's curve used to switch a notebook's inline backend to Agg."""
    _write_logs(tmp_path / "run")
    before = matplotlib.get_backend()
    matplotlib.use("svg")
    try:
        path = plot_learning_curve(tmp_path / "run")
        assert path.exists() and path.stat().st_size > 0
        assert matplotlib.get_backend() == "svg"
    finally:
        matplotlib.use(before)
