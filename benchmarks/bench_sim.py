"""Simulator throughput: ORCA alone and the full step, for batch sizes 1/16/256 and 5/10 humans.

Run: ``python benchmarks/bench_sim.py [--cpu avx2]`` (``mibe-lab bench`` prints the summary against
CrowdNav and the targets). Prints env-steps/s (batch x steps per second of wall time) and the numba
compile time measured in a fresh subprocess with an empty cache. The full step includes ORCA for the
humans, event detection and resets of finished episodes (a stationary robot policy, so episodes end
by timeout or collision as in training loops, or the ORCA robot). The timers and the CrowdNav
figures are ``mibe_lab.cli.bench``'s; ``--cpu avx2`` turns off the AVX-512 paths (``AVX2`` there).
Then per scene: the ORCA robot's decision at batch 1, one gymnasium ``env.step`` (reward included)
and a reset's cost per episode at batch 256. Last, per real-crowd scene (``mibe_lab.sim.real_crowd``,
replay mode, a still robot seeing 5, resets included): env-steps/s at batch 1 and 256, beside the
simulator's full step with as many humans as the recording has on the scene on average (5 circle
crossers, the rest square crossers). ``benchmarks/README.md`` keeps the figures and their ratios to
the targets and to CrowdNav.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile

import numpy as np

from mibe_lab.cli.bench import (
    CPUS,
    ROWS,
    SCENES,
    check_cpu,
    cpu_report,
    env_step_us,
    loop_rate,
    robot_act_us,
    timeit,
    use_cpu,
)
from mibe_lab.config import REAL_SCENES, scenario_config
from mibe_lab.sim.crowd import CrowdSim
from mibe_lab.sim.real_crowd import RealCrowdSim
from mibe_lab.sim.replay import timeline

BATCHES = (1, 16, 256)


def bench_orca(batch: int, humans: int) -> float:
    sim = CrowdSim(scenario_config(SCENES[humans]), batch)
    sim.reset(np.arange(batch))
    return batch / timeit(sim.human_velocities)


def bench_step(batch: int, humans: int, robot: str = "still") -> float:
    return loop_rate(batch, humans, robot)


def bench_reset(humans: int, batch: int = 256) -> float:
    """Microseconds per episode of ``CrowdSim.reset`` over a batch of ``batch`` new crowds."""
    sim = CrowdSim(scenario_config(SCENES[humans]), batch)
    first = [0]

    def one() -> None:
        sim.reset(np.arange(first[0], first[0] + batch))
        first[0] += batch

    return 1e6 * timeit(one) / batch


def still_loop(sim: CrowdSim | RealCrowdSim, batch: int) -> float:
    """Env-steps per second of a still robot in ``sim``, finished episodes reset as they end."""
    sim.reset(np.arange(batch))
    next_seed = [batch]
    still = np.zeros((batch, 2))

    def one_step() -> None:
        sim.step(still)
        if sim.done.any():
            idx = np.nonzero(sim.done)[0]
            sim.reset(np.arange(next_seed[0], next_seed[0] + len(idx)), idx)
            next_seed[0] += len(idx)

    return batch / timeit(one_step)


def present_on_average(scene: str) -> int:
    """The recording's mean number of pedestrians on the scene (over steps with anybody), rounded."""
    present = np.isfinite(timeline(scene).positions[..., 0]).sum(1)
    return int(round(present[present > 0].mean()))


def bench_replay(scene: str, batch: int) -> float:
    """Env-steps/s of a replayed scene (``still_loop``)."""
    return still_loop(RealCrowdSim(scenario_config(scene), batch), batch)


def bench_simulated(humans: int, batch: int) -> float:
    """Env-steps/s of the simulator with ``humans`` humans (5 circle, the rest square crossers)."""
    config = scenario_config("dense", num_square_humans=max(humans - 5, 0))
    return still_loop(CrowdSim(config, batch), batch)


def compile_time() -> float:
    """Wall time of the first ORCA call in a fresh process with an empty numba cache."""
    code = (
        "import time, numpy as np; t = time.perf_counter();"
        "from mibe_lab.sim.orca import orca_velocities as f;"
        "f(np.zeros((1, 2, 2)) + [[[0, 0], [1, 0]]], np.zeros((1, 2, 2)), np.zeros((1, 2, 2)),"
        "np.full((1, 2), 0.3), np.ones((1, 2)));"
        "print(time.perf_counter() - t)"
    )
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        out = subprocess.run(
            [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
        )
    return float(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cpu", choices=tuple(CPUS), default="native", help="act as this CPU")
    args = parser.parse_args()
    use_cpu(args.cpu, [__file__, *sys.argv[1:]])
    check_cpu(args.cpu)
    print(cpu_report())
    print(f"numba compile + import (fresh cache): {compile_time():.2f} s")
    print(
        f"{'humans':>6} {'batch':>6} {'ORCA env-steps/s':>18} {'full step (still)':>18} "
        f"{'full step (ORCA robot)':>23}"
    )
    for humans in SCENES:
        for batch in BATCHES:
            print(
                f"{humans:>6} {batch:>6} {bench_orca(batch, humans):>18,.0f} "
                f"{bench_step(batch, humans):>18,.0f} {bench_step(batch, humans, 'orca'):>23,.0f}"
            )
    print(
        "CrowdNav (full loop, ORCA robot, batch 1): " + "; ".join(f"{r.name}: {r.crowdnav}" for r in ROWS[:2])
    )
    print(
        f"{'humans':>6} {'ORCA robot act, batch 1 (us)':>29} {'env.step (us)':>14} "
        f"{'reset per episode, batch 256 (us)':>34}"
    )
    for humans in SCENES:
        print(
            f"{humans:>6} {robot_act_us(humans):>29.1f} {env_step_us(humans):>14.1f} "
            f"{bench_reset(humans):>34.1f}"
        )
    head = f"{'scene':>6} {'on scene':>9} {'batch':>6} {'replayed env-steps/s':>21}"
    print(f"{head} {'simulated, same humans':>23}")
    for scene in REAL_SCENES:
        humans = present_on_average(scene)
        for batch in (1, 256):
            try:
                simulated = f"{bench_simulated(humans, batch):>23,.0f}"
            except ValueError:  # the square cannot place that many humans apart
                simulated = f"{'placement fails':>23}"
            print(f"{scene:>6} {humans:>9} {batch:>6} {bench_replay(scene, batch):>21,.0f} {simulated}")


if __name__ == "__main__":
    main()
