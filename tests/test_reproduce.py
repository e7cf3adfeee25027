import csv

import pytest

from mibe_lab.config import scenario_config
from mibe_lab.evaluate import run_episodes
from mibe_lab.policies import make_policy
from mibe_lab.reproduce import BATCH, available_methods, reproduce, shipped_checkpoint
from mibe_lab.settings import DATA_DIR


def test_reproduce_writes_tables_and_figures(tmp_path):
    results = reproduce(tmp_path, episodes=4, scenes=("general_dense",))
    assert "orca" in results["general_dense"]
    for name in ("table1_general_dense.csv", "table1_general_dense.md", "metrics_general_dense.json",
                 "fig7_general_dense.png", "episodes_general_dense.csv"):
        assert (tmp_path / name).stat().st_size > 0
    rows = list(csv.DictReader((tmp_path / "table1_general_dense.csv").open()))
    assert [r["method"] for r in rows] == available_methods("general_dense")
    assert float(rows[0]["success_rate"]) + float(rows[0]["collision_rate"]) + \
        float(rows[0]["timeout_rate"]) == 1.0


SHIPPED = DATA_DIR / "results" / "episodes_general_dense.csv"


@pytest.mark.skipif(not SHIPPED.exists(), reason="no shipped results")
def test_shipped_results_come_from_shipped_checkpoints():
    """Re-evaluate the first batch of test episodes of every shipped method; outcomes must match."""
    stored = [r for r in csv.DictReader(SHIPPED.open())]
    config = scenario_config("general_dense")
    for method in available_methods("general_dense"):
        kwargs = {} if method == "orca" else {"checkpoint": shipped_checkpoint("general_dense", method)}
        n = BATCH  # the first batch exactly as reproduce simulated it
        rec = run_episodes(make_policy(method, config, **kwargs), config, n, batch_size=BATCH)
        mine = [(int(s), o, f"{t:.2f}") for s, o, t in zip(rec.seeds, rec.outcome, rec.time, strict=True)]
        theirs = [(int(r["seed"]), r["outcome"], r["time"]) for r in stored if r["method"] == method][:n]
        assert mine == theirs, method
