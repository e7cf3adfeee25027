"""The behaviour tables and the direction reward's paired effect, on hand-built episode files."""

import numpy as np
import pytest

from mibe_lab.behaviour import COLUMNS
from mibe_lab.evaluate import EpisodeRecords
from mibe_lab.results.behaviour import behaviour_rows, direction_effect, write_behaviour_tables
from mibe_lab.results.tables import write_episodes


def _records(times, speed, crowds=4):
    """``crowds`` successful episodes of ``times`` s, every behaviour column ``speed``."""
    times = np.asarray(times, dtype=float)
    return EpisodeRecords(
        seeds=2_000_000 + np.arange(crowds),
        outcome=np.array(["success"] * crowds),
        time=times,
        steps=np.round(times / 0.25).astype(np.int64),
        unsafe_steps=np.zeros(crowds, np.int64),
        min_separation=np.full(crowds, 0.3),
        behaviour={k: np.full(crowds, speed) for k in COLUMNS},
    )


def test_rows_are_mean_and_sd_over_seeds_and_the_effect_is_paired(tmp_path):
    rows = {}
    for k, suffix in enumerate(("", "_seed1", "_seed2")):
        for planning in ("greedy", "tree search"):
            # with the direction reward: 1 s slower on every crowd, seed k speed 0.7 + 0.1 k
            rows[f"mibe{suffix} ({planning})"] = _records([11.0] * 4, 0.7 + 0.1 * k)
            rows[f"mibe_position{suffix} ({planning})"] = _records([10.0] * 4, 0.9)
        rows[f"mibe{suffix}"] = rows[f"mibe{suffix} (tree search)"]
    write_episodes(rows, tmp_path / "episodes_dense.csv")
    table = behaviour_rows("dense", tmp_path)
    assert table["mibe"]["seeds"] == 3
    assert table["mibe"]["mean_speed_mean"] == pytest.approx(0.8)
    assert table["mibe"]["mean_speed_sd"] == pytest.approx(0.1)
    assert table["mibe_position (greedy)"]["mean_speed_sd"] == pytest.approx(0.0)
    effect = direction_effect("dense", tmp_path)
    assert set(effect) == {("MIBE-DRL network", False), ("MIBE-DRL network", True)}
    time = effect[("MIBE-DRL network", True)]["time"]
    assert time.estimate == pytest.approx(1.0) and time.interval == pytest.approx((1.0, 1.0))
    assert effect[("MIBE-DRL network", True)]["time_per_seed"] == pytest.approx({0: 1.0, 1: 1.0, 2: 1.0})
    write_behaviour_tables(tmp_path, "dense")
    text = (tmp_path / "behaviour_dense.md").read_text()
    assert "| mibe | 3 | " in text and "0.80 ± 0.10" in text
    assert (tmp_path / "behaviour_dense.csv").read_text().startswith("row,seeds,path_ratio_mean")


def test_episodes_without_behaviour_columns_are_refused(tmp_path):
    rec = _records([10.0] * 4, 0.9)
    rec.behaviour = None
    write_episodes({"mibe": rec}, tmp_path / "episodes_dense.csv")
    with pytest.raises(ValueError, match="no behaviour columns"):
        behaviour_rows("dense", tmp_path)
