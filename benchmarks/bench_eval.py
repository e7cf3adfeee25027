"""Evaluation throughput: ``run_episodes`` of the MIBE policy on 500 general_dense test episodes.

Run: ``python benchmarks/bench_eval.py`` (``--episodes``, ``--width``, ``--depths``, ``--checkpoint``).
Prints, for the eq. 25 search at w = 2, d = 5 and for d = 1 (plain argmax Q) on the same episodes:
wall time (minutes), episodes/s, simulated steps/s and the outcome rates, with the load average of
the machine before and after (other processes on a 2-core machine slow every number).

Weights: the shipped checkpoint ``data/checkpoints/general_dense/mibe.pt`` if present, else a
randomly initialised MIBE (``torch.manual_seed(0)``) with a constant-velocity crowd model; the
first line says which. Episode lengths, hence the time, depend on the weights: a random network
mostly times out (100 steps), a trained one mostly reaches the goal in about 40. ``run_episodes``
steps its whole batch until the last episode ends, so the longest episode sets the cost.
Target: <= 3 minutes for d = 5, one torch thread.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np
import torch

from mibe_lab.config import PlanConfig, RewardConfig, TrainConfig, scenario_config
from mibe_lab.evaluate import compute_metrics, run_episodes
from mibe_lab.naming import checkpoint_path
from mibe_lab.nets import MIBE, ConstantVelocityPredictor
from mibe_lab.policies import make_policy
from mibe_lab.policies.learned import QPlanningPolicy

DEFAULT_CHECKPOINT = checkpoint_path("general_dense", "mibe")
TARGET_MINUTES = 3.0


def _policy(checkpoint: Path, config, width: int, depth: int) -> QPlanningPolicy:
    if checkpoint.exists():
        return make_policy("mibe", config, checkpoint=checkpoint, planning_width=width, planning_depth=depth)
    torch.manual_seed(0)
    return QPlanningPolicy(
        MIBE().eval(),
        ConstantVelocityPredictor(dt=config.time_step),
        config,
        RewardConfig(),
        PlanConfig(width=width, depth=depth),
        gamma=TrainConfig().gamma,
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=500)
    parser.add_argument("--width", type=int, default=2)
    parser.add_argument("--depths", type=int, nargs="+", default=[5, 1])
    parser.add_argument("--batch-size", type=int, default=500)
    parser.add_argument("--checkpoint", type=Path, default=DEFAULT_CHECKPOINT)
    args = parser.parse_args()
    torch.set_num_threads(1)
    config = scenario_config("general_dense")
    weights = (
        f"checkpoint {args.checkpoint}"
        if args.checkpoint.exists()
        else f"RANDOM weights (torch.manual_seed(0)) + constant-velocity predictor: no checkpoint "
        f"at {args.checkpoint}"
    )
    print(f"MIBE on {args.episodes} general_dense test episodes (batch {args.batch_size}); {weights}")
    print(
        f"torch {torch.__version__}, {torch.get_num_threads()} thread; {os.cpu_count()} CPUs, "
        f"load average {os.getloadavg()[0]:.2f} before"
    )
    for depth in args.depths:
        policy = _policy(args.checkpoint, config, args.width, depth)
        start = time.perf_counter()
        records = run_episodes(policy, config, args.episodes, batch_size=args.batch_size)
        seconds = time.perf_counter() - start
        m = compute_metrics(records)
        verdict = "met" if seconds <= 60 * TARGET_MINUTES else "MISSED"
        target = f" (target <= {TARGET_MINUTES:g} min: {verdict})" if depth == 5 else ""
        print(
            f"\nw = {args.width}, d = {depth}: {seconds / 60:.2f} min = {args.episodes / seconds:.2f} "
            f"episodes/s{target}"
        )
        print(
            f"  {int(records.steps.sum()):,} episode steps ({records.steps.sum() / seconds:,.0f}/s), "
            f"longest episode {int(records.steps.max())} steps, mean {np.mean(records.steps):.1f}"
        )
        print(
            f"  success {m['success_rate']:.3f}, collision {m['collision_rate']:.3f}, "
            f"timeout {m['timeout_rate']:.3f}; load average now {os.getloadavg()[0]:.2f}"
        )


if __name__ == "__main__":
    main()
