"""``mibe-lab bench``: its verdicts, its table, the CPU switch. Timing itself is never asserted."""

from __future__ import annotations

import subprocess
import sys

import pytest

from mibe_lab.cli import bench


def test_a_faster_figure_meets_a_speed_target_and_a_slower_one_misses():
    loop = bench.ROWS[0]  # steps/s, higher is better, CrowdNav 5273-5386
    assert loop.met(16000) and not loop.met(15999)
    assert bench.verdict(loop, 21318.0) == "4.0x CrowdNav; target >= 16,000 steps/s: met"
    act = bench.ROWS[4]  # us, lower is better, CrowdNav 16.7-17.1
    assert act.met(17.0) and not act.met(17.1)
    assert bench.verdict(act, 33.8) == "0.5x CrowdNav; target <= 17 us: MISSED"


def test_a_row_without_a_crowdnav_figure_reports_the_target_only():
    assert bench.verdict(bench.ROWS[-1], 7.5) == "target <= 10 ms: met"


def test_the_table_has_one_line_per_row():
    lines = bench.table([1.0] * len(bench.ROWS)).splitlines()
    assert len(lines) == 2 + len(bench.ROWS)
    first = "| full loop, ORCA robot, batch 1, 5 humans | 1 steps/s | 5,273-5,386 steps/s |"
    assert lines[2].startswith(first)


def test_an_unknown_cpu_is_named():
    with pytest.raises(ValueError, match=r"cpu='avx9'; allowed: \('native', 'avx2'\)"):
        bench.use_cpu("avx9", [])


def test_the_avx2_switch_takes_effect_in_the_new_process():
    code = (
        "import sys; from mibe_lab.cli import bench; bench.use_cpu('avx2', ['-c', sys.argv[1], sys.argv[1]]);"
        "bench.check_cpu('avx2'); print(bench.cpu_report())"
    )
    out = subprocess.run([sys.executable, "-c", code, code], capture_output=True, text=True, check=True)
    assert "torch kernels AVX2" in out.stdout or "torch kernels DEFAULT" in out.stdout
    assert "numba CPU haswell" in out.stdout
    assert "NumPy AVX-512 (X86_V4) off" in out.stdout


@pytest.mark.parametrize("method", ["sarl", "mibe"])
def test_the_update_benchmark_times_every_phase_of_a_real_update(method, tmp_path, monkeypatch):
    """``benchmarks/bench_update.py`` on a trainer with real replay windows (figures not asserted)."""
    from pathlib import Path

    monkeypatch.syspath_prepend(str(Path(__file__).parents[1] / "benchmarks"))
    import bench_update

    trainer = bench_update.filled_trainer(method, "general_dense", 2, tmp_path)
    updates = trainer.counters["updates"]
    times = bench_update.phases(trainer, min_time=0.05)
    expected = {"update", "sample", "forward", "backward", "adam"}
    expected |= {"predictor"} if method == "mibe" else {"act"}
    assert set(times) == expected
    assert all(v == v and v > 0 for k, v in times.items() if k != "backward")
    assert trainer.counters["updates"] > updates  # the update really ran


def test_the_matmul_ceiling_is_measured_for_every_shape(monkeypatch):
    from pathlib import Path

    monkeypatch.syspath_prepend(str(Path(__file__).parents[1] / "benchmarks"))
    import bench_update

    rates = bench_update.matmul_rates(min_time=0.02)
    assert set(rates) == set(bench_update.MATMUL_SHAPES) and all(r > 0 for r in rates.values())
