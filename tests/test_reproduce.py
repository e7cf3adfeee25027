import csv

from mibe_lab.reproduce import available_methods, reproduce


def test_reproduce_writes_tables_and_figures(tmp_path):
    results = reproduce(tmp_path, episodes=4, scenes=("general_dense",))
    assert "orca" in results["general_dense"]
    for name in ("table_general_dense.csv", "table_general_dense.md", "metrics_general_dense.json",
                 "fig_general_dense.png"):
        assert (tmp_path / name).stat().st_size > 0
    rows = list(csv.DictReader((tmp_path / "table_general_dense.csv").open()))
    assert [r["method"] for r in rows] == available_methods("general_dense")
    assert float(rows[0]["success_rate"]) + float(rows[0]["collision_rate"]) + \
        float(rows[0]["timeout_rate"]) == 1.0
