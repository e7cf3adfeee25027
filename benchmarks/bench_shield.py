"""The shield's own latency per decision at batch 1, on the shipped policies' own episodes.

Run: ``python benchmarks/bench_shield.py [--scene dense] [--horizon 8] [--fallback latest]``
(default: the scene's shield setting, ``mibe_lab.config.shield_config``). For ORCA and the six
learned methods (seed-0 checkpoints) it runs ``--episodes`` validation crowds one at a time and
times every ``Shielded.act`` inside the shield (``last_seconds``: the wrapped policy's own call
excluded, the ranking the shield asks of it included, since that is time the shield adds). Prints
the median, 90th and 99th percentile and the share of decisions the shield changed.
Target: <= 1 ms per decision at batch 1 (median).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys

import numpy as np
import torch

from mibe_lab.cli.bench import CPUS, check_cpu, cpu_report, use_cpu
from mibe_lab.config import LEARNED_METHODS, scenario_config, shield_config
from mibe_lab.evaluate import episode_seeds
from mibe_lab.naming import checkpoint_path
from mibe_lab.policies import make_policy
from mibe_lab.policies.shield import Shielded
from mibe_lab.sim.crowd import CrowdSim


def shield_ms(method: str, scene: str, episodes: int, **setting: object) -> tuple[np.ndarray, float]:
    """Per-decision shield ms of ``method`` over ``episodes`` validation crowds, and its override share."""
    config = scenario_config(scene)
    kwargs = {} if method == "orca" else {"checkpoint": checkpoint_path(scene, method)}
    chosen = dataclasses.replace(shield_config(scene), **setting)
    shield = Shielded(make_policy(method, config, **kwargs), config, chosen)
    sim, times = CrowdSim(config, 1), []
    for seed in episode_seeds("val", episodes):
        sim.reset([seed])
        shield.reset(1)
        while not sim.done[0]:
            velocity = shield.act(sim.robot, sim.humans)
            times.append(1e3 * shield.last_seconds)
            sim.step(velocity)
    return np.array(times), shield.stats()["override_fraction"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cpu", choices=tuple(CPUS), default="native", help="act as this CPU")
    parser.add_argument("--scene", choices=("general_dense", "dense"), default="general_dense")
    parser.add_argument("--episodes", type=int, default=5)
    parser.add_argument("--horizon", type=int, default=None, help="horizon_steps (default: the scene's)")
    parser.add_argument("--fallback", default=None, help="widest or latest (default: the scene's)")
    args = parser.parse_args()
    use_cpu(args.cpu, [__file__, *sys.argv[1:]])
    check_cpu(args.cpu)
    torch.set_num_threads(1)
    print(cpu_report())
    given = (("horizon_steps", args.horizon), ("fallback", args.fallback))
    setting = {k: v for k, v in given if v is not None}
    print(f"{args.scene}: {dataclasses.replace(shield_config(args.scene), **setting)}")
    print(f"{'method':>8} {'decisions':>9} {'median ms':>9} {'p90 ms':>7} {'p99 ms':>7} {'changed':>8}")
    for method in ("orca", *LEARNED_METHODS):
        ms, changed = shield_ms(method, args.scene, args.episodes, **setting)
        p50, p90, p99 = np.percentile(ms, [50, 90, 99])
        print(f"{method:>8} {len(ms):>9} {p50:>9.3f} {p90:>7.3f} {p99:>7.3f} {changed:>8.3f}")


if __name__ == "__main__":
    main()
