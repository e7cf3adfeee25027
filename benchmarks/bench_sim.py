"""Simulator throughput: ORCA alone and the full step, for batch sizes 1/16/256 and 5/10 humans.

Run: ``python benchmarks/bench_sim.py`` (or ``mibe-lab bench``). Prints env-steps/s (batch x steps
per second of wall time) and the numba compile time measured in a fresh subprocess with an empty
cache. The full step includes ORCA for the humans, event detection and resets of finished episodes
(a stationary robot policy, so episodes end by timeout or collision as in training loops).
For scale: CrowdNav's own loop runs 3,535 steps/s with 5 humans and 1,429 with 10 on a 2-core CPU.
Then per scene: the ORCA robot's decision at batch 1, one gymnasium ``env.step`` (reward included)
and a reset's cost per episode at batch 256. ``benchmarks/README.md`` keeps the figures and their
ratios to the targets and to CrowdNav.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time

import numpy as np

from mibe_lab.config import scenario_config
from mibe_lab.policies.orca import OrcaPolicy
from mibe_lab.sim.crowd import CrowdSim
from mibe_lab.sim.orca import orca_velocities

BATCHES = (1, 16, 256)
SCENES = {5: "general_dense", 10: "dense"}


def _timeit(fn, min_time: float = 1.0) -> float:
    """Seconds per call, repeating until ``min_time`` has passed (after one warm-up call)."""
    fn()
    calls, start = 0, time.perf_counter()
    while time.perf_counter() - start < min_time:
        fn()
        calls += 1
    return (time.perf_counter() - start) / calls


def bench_orca(batch: int, humans: int) -> float:
    sim = CrowdSim(scenario_config(SCENES[humans]), batch)
    sim.reset(np.arange(batch))
    return batch / _timeit(sim.human_velocities)


def bench_step(batch: int, humans: int, robot: str = "still") -> float:
    config = scenario_config(SCENES[humans])
    sim = CrowdSim(config, batch)
    sim.reset(np.arange(batch))
    policy = OrcaPolicy(config)
    next_seed = [batch]

    def one_step() -> None:
        velocity = policy.act(sim.robot, sim.humans) if robot == "orca" else np.zeros((batch, 2))
        sim.step(velocity)
        if sim.done.any():
            idx = np.nonzero(sim.done)[0]
            sim.reset(np.arange(next_seed[0], next_seed[0] + len(idx)), idx)
            next_seed[0] += len(idx)

    return batch / _timeit(one_step)


def bench_robot_act(humans: int) -> float:
    """Microseconds per ORCA robot decision at batch 1 (``OrcaPolicy.act``)."""
    config = scenario_config(SCENES[humans])
    sim = CrowdSim(config, 1)
    sim.reset([0])
    policy = OrcaPolicy(config)
    return 1e6 * _timeit(lambda: policy.act(sim.robot, sim.humans))


def bench_env_step(humans: int) -> float:
    """Microseconds per gymnasium ``CrowdNavEnv.step`` (random actions, reward included)."""
    from mibe_lab.env import CrowdNavEnv

    env = CrowdNavEnv(scenario_config(SCENES[humans]))
    env.reset(seed=0)
    rng = np.random.default_rng(0)

    def one() -> None:
        _, _, terminated, truncated, _ = env.step(int(rng.integers(81)))
        if terminated or truncated:
            env.reset()

    return 1e6 * _timeit(one)


def bench_reset(humans: int, batch: int = 256) -> float:
    """Microseconds per episode of ``CrowdSim.reset`` over a batch of ``batch`` new crowds."""
    sim = CrowdSim(scenario_config(SCENES[humans]), batch)
    first = [0]

    def one() -> None:
        sim.reset(np.arange(first[0], first[0] + batch))
        first[0] += batch

    return 1e6 * _timeit(one) / batch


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
    assert orca_velocities is not None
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
    print("CrowdNav reference (full loop, ORCA robot, batch 1): 3,535 (5 humans), 1,429 (10)")
    print(
        f"{'humans':>6} {'ORCA robot act, batch 1 (us)':>29} {'env.step (us)':>14} "
        f"{'reset per episode, batch 256 (us)':>34}"
    )
    for humans in SCENES:
        print(
            f"{humans:>6} {bench_robot_act(humans):>29.1f} {bench_env_step(humans):>14.1f} "
            f"{bench_reset(humans):>34.1f}"
        )


if __name__ == "__main__":
    main()
