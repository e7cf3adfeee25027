"""``results.portability``: fingerprints, path hashes, the whole-results comparison, the CLI check."""

import csv
import json
import shutil
import subprocess
import sys

import numpy as np
import pytest

from mibe_lab.results.portability import (
    EXACT_KEYS,
    NEAR_TIE,
    Parting,
    compare_results,
    fingerprint,
    format_report,
    path_hashes,
    read_table_cells,
    same_bits,
)
from mibe_lab.settings import DATA_DIR


def test_fingerprint_names_what_decides_the_last_bits():
    here = fingerprint()
    assert set(EXACT_KEYS) <= set(here)
    assert same_bits(here, here)
    assert not same_bits(
        {**here, "torch_cpu_capability": "AVX2" if here["torch_cpu_capability"] != "AVX2" else "X"}
    )
    assert not same_bits(None)  # no stored fingerprint: never claimed exact
    assert same_bits({**here, "numpy": "0.0"})  # NumPy's kernels no longer decide a trajectory


def test_path_hashes_see_the_last_bit():
    path = np.arange(27, dtype=float).reshape(3, 9)
    moved = path.copy()
    moved[2, 1] = np.nextafter(moved[2, 1], np.inf)
    a, b = path_hashes(path), path_hashes(moved)
    assert a.dtype == np.uint32 and len(a) == 3
    assert (a[:2] == b[:2]).all() and a[2] != b[2]


def test_a_parting_is_explained_only_below_the_near_tie_line():
    assert Parting("sarl", 1, 3, NEAR_TIE / 2).near_tie
    assert not Parting("sarl", 1, 3, NEAR_TIE).near_tie
    assert not Parting("orca", 1, 3, float("inf")).near_tie
    assert not Parting("orca", 1, -1, float("nan")).near_tie  # the initial state differs: never a tie


def test_read_table_cells(tmp_path):
    path = tmp_path / "cells.md"
    path.write_text(
        "intro\n\n| method | success | time |\n|---|---|---|\n"
        "| orca | 0.386 | 10.69 |\n| sarl | 0.99 | 10.4 |\n"
    )
    assert read_table_cells(path) == {
        ("orca", "success"): "0.386",
        ("orca", "time"): "10.69",
        ("sarl", "success"): "0.99",
        ("sarl", "time"): "10.4",
    }


def _results_copy(tmp_path):
    src = DATA_DIR / "results"
    if not (src / "episodes_crowdnav_classic.csv").exists():
        pytest.skip("no shipped results")
    folder = tmp_path / "here"
    folder.mkdir()
    for name in ("episodes_crowdnav_classic.csv", "table_crowdnav_classic.md"):
        shutil.copy(src / name, folder / name)
    return folder


def test_compare_results_counts_what_moves(tmp_path):
    folder = _results_copy(tmp_path)
    report = compare_results(folder, scenes=("crowdnav_classic",))["crowdnav_classic"]
    shipped = sum(1 for _ in csv.DictReader((folder / "episodes_crowdnav_classic.csv").open()))
    assert shipped >= 3500  # 7 rows of 500 crowds, and their shielded twins
    assert report["rows"] == shipped and report["outcomes"] == report["times"] == report["separations"] == 0
    assert report["cells"] == []
    # one outcome, one time and one separation moved; margins recorded: one near-tie, one not
    path = folder / "episodes_crowdnav_classic.csv"
    rows = list(csv.DictReader(path.open()))
    rows[0]["outcome"] = "timeout" if rows[0]["outcome"] != "timeout" else "success"
    rows[1]["time"] = f"{float(rows[1]['time']) + 0.25:.2f}"
    rows[2]["min_separation"] = f"{float(rows[2]['min_separation']) + 1e-6:.6f}"
    for i, row in enumerate(rows):
        row["min_margin"] = {0: "3e-07", 1: "0.2"}.get(i, "inf")
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    table = folder / "table_crowdnav_classic.md"
    cells = read_table_cells(table)
    (row, column), value = next(iter(cells.items()))
    table.write_text(table.read_text().replace(f"| {value} |", "| 9.999 |", 1))
    report = compare_results(folder, scenes=("crowdnav_classic",))["crowdnav_classic"]
    assert (report["outcomes"], report["times"], report["separations"]) == (1, 1, 1)
    assert report["evaluated"] == shipped and report["with_margin"] == 3 and report["near_ties"] == 1
    assert len(report["cells"]) >= 1 and "-> 9.999" in report["cells"][0]
    text = format_report({"crowdnav_classic": report}, fingerprint(), None)
    assert (
        "1 outcomes, 1 times, 1 minimum separations" in text
        and "1 of the 3 differing rows had a near-tie" in text
    )


def test_cli_check_compares_a_folder_and_writes_the_report(tmp_path, capsys):
    from mibe_lab.cli import main

    folder = _results_copy(tmp_path)
    assert main(["reproduce", "--check", "--tables-only", "--out", str(folder)]) == 0
    out = capsys.readouterr().out
    shipped = sum(1 for _ in csv.DictReader((folder / "episodes_crowdnav_classic.csv").open()))
    assert f"crowdnav_classic: {shipped} rows" in out and "no table cell moves" in out
    assert (folder / "check.md").read_text().startswith("this machine:")
    assert main(["reproduce", "--check", "--tables-only", "--out", str(tmp_path / "empty")]) == 2
    assert "holds no episodes_<scene>.csv" in capsys.readouterr().err
    assert main(["reproduce", "--check", "--only-new"]) == 2


def test_a_wrong_data_root_is_a_one_line_error(tmp_path):
    """Regression: MIBE_LAB_DATA=/nonexistent printed a traceback from the import of settings."""
    env = {"MIBE_LAB_DATA": str(tmp_path / "nonexistent"), "PATH": "/usr/bin:/bin"}
    evaluate = "-m mibe_lab.cli evaluate --method orca --scenario general_dense --episodes 1".split()
    for args in (
        evaluate,
        ["-m", "mibe_lab.cli", "retrain", "--status"],
    ):
        out = subprocess.run([sys.executable, *args], env=env, capture_output=True, text=True, timeout=120)
        assert out.returncode == 2, out.stderr
        assert "Traceback" not in out.stderr and len(out.stderr.strip().splitlines()) == 1, out.stderr
        assert "nonexistent" in out.stderr and "has no checkpoints/ folder" in out.stderr


def test_stored_fingerprint_is_shipped_with_the_paths():
    path = DATA_DIR / "results" / "platform.json"
    if not path.exists():
        pytest.skip("no shipped results")
    stored = json.loads(path.read_text())
    assert set(EXACT_KEYS) <= set(stored)
    for scene in ("general_dense", "dense", "crowdnav_classic"):
        assert (DATA_DIR / "results" / f"paths_{scene}.npz").exists(), scene
