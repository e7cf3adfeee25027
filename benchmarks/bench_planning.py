"""Decision latency of the eq. 25 planner: one ``QPlanningPolicy.act`` on one CPU thread.

Run: ``python benchmarks/bench_planning.py`` (``--humans 10`` for the dense scene). Prints

* batch-1 latency at w = 2, d = 5 (median and 90th percentile, ms) with where the time goes
  (Q network, state predictor, reward, the tree bookkeeping itself);
* batch-16 throughput (decisions/s);
* batch-1 latency for d = 1..5 (w = 2).

Uses the real MIBE network and ``StatePredictor`` (untrained: timing does not depend on the weights);
if ``mibe_lab.nets`` does not provide them it falls back to stand-ins of similar size and says so.
States come from the simulator (circle crossing), so the tree sees realistic crowds.
Target: <= 10 ms per decision at batch 1.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections import defaultdict

import numpy as np
import torch

from mibe_lab.cli.bench import CPUS, call_times, check_cpu, cpu_report, mid_episode_states, use_cpu
from mibe_lab.config import PlanConfig, RewardConfig, scenario_config
from mibe_lab.policies.learned import QPlanningPolicy


def _networks() -> tuple[torch.nn.Module, torch.nn.Module, str]:
    try:
        from mibe_lab.nets import MIBE, StatePredictor

        return MIBE().eval(), StatePredictor().eval(), "real MIBE network + StatePredictor"
    except ImportError:
        return _StandInQ().eval(), _StandInPredictor(), "STAND-INS (mibe_lab.nets not importable)"


class _StandInQ(torch.nn.Module):
    """Contract Q net of roughly MIBE's size: per-human MLP, GRU cell, attention pooling, head."""

    kind, recurrent = "q", True

    def __init__(self, width: int = 64) -> None:
        super().__init__()
        self.embed = torch.nn.Sequential(
            torch.nn.Linear(13, 150), torch.nn.ReLU(), torch.nn.Linear(150, width), torch.nn.ReLU()
        )
        self.gru = torch.nn.GRUCell(width, width)
        self.score = torch.nn.Linear(width, 1)
        self.head = torch.nn.Sequential(
            torch.nn.Linear(width, 128), torch.nn.ReLU(), torch.nn.Linear(128, 81)
        )

    def q_values(self, robot, humans, mask=None, hidden=None):
        b, t, n, _ = humans.shape
        x = torch.cat([robot.unsqueeze(2).expand(b, t, n, 6), humans], -1)
        x = torch.cat([torch.cat([robot, torch.zeros(b, t, 7)], -1).unsqueeze(2), x], 2)
        e = self.embed(x[:, -1]).reshape(b * (n + 1), -1)
        h = self.gru(e, None if hidden is None else hidden.reshape(b * (n + 1), -1)).reshape(b, n + 1, -1)
        pooled = (torch.softmax(self.score(h), 1) * h).sum(1)
        return self.head(pooled).unsqueeze(1), h


class _StandInPredictor(torch.nn.Module):
    def forward(self, humans, mask=None):
        nxt = humans.clone()
        nxt[..., :2] += 0.25 * humans[..., 2:4]
        return nxt


def _policy(net, predictor, config, depth: int, width: int = 2) -> QPlanningPolicy:
    return QPlanningPolicy(
        net, predictor, config, RewardConfig(), PlanConfig(width=width, depth=depth), gamma=0.9
    )


def _breakdown(policy: QPlanningPolicy, robot, humans, repeats: int) -> dict[str, float]:
    """Mean ms per decision spent in each component (wrapping the callables the planner uses)."""
    spent: dict[str, float] = defaultdict(float)

    def timed(name, fn):
        def wrapper(*args, **kwargs):
            start = time.perf_counter()
            out = fn(*args, **kwargs)
            spent[name] += (time.perf_counter() - start) * 1e3
            return out

        return wrapper

    policy.q_fn = timed("Q network (incl. featurize)", policy.q_fn)
    policy.predictor = timed("state predictor", policy.predictor)
    policy.reward_fn = timed("reward + events", policy.reward_fn)
    total = call_times(lambda: policy.act(robot, humans), repeats).sum()
    spent = {k: v * repeats / (repeats + 3) for k, v in spent.items()}  # drop the warm-up share
    spent["tree search + policy bookkeeping"] = total - sum(spent.values())
    return {k: v / repeats for k, v in spent.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--humans", type=int, default=5, choices=(5, 10))
    parser.add_argument("--repeats", type=int, default=200)
    parser.add_argument("--cpu", choices=tuple(CPUS), default="native", help="act as this CPU")
    args = parser.parse_args()
    use_cpu(args.cpu, [__file__, *sys.argv[1:]])
    check_cpu(args.cpu)
    print(cpu_report())
    torch.set_num_threads(1)
    net, predictor, what = _networks()
    config = scenario_config("general_dense" if args.humans == 5 else "dense")
    print(
        f"networks: {what}; {args.humans} humans; torch {torch.__version__}, 1 thread; "
        f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs (other processes slow "
        "the median: compare the minimum)"
    )

    robot, humans = mid_episode_states(1, args.humans)
    policy = _policy(net, predictor, config, depth=5)
    t = call_times(lambda: policy.act(robot, humans), args.repeats)
    print(
        f"\nbatch 1, w=2, d=5: median {np.median(t):.2f} ms, min {t.min():.2f} ms, "
        f"p90 {np.percentile(t, 90):.2f} ms per decision (target <= 10 ms)"
    )
    for name, ms in _breakdown(_policy(net, predictor, config, depth=5), robot, humans, args.repeats).items():
        print(f"  {name:34s} {ms:6.2f} ms")

    robot16, humans16 = mid_episode_states(16, args.humans)
    policy = _policy(net, predictor, config, depth=5)
    t16 = call_times(lambda: policy.act(robot16, humans16), max(args.repeats // 4, 10))
    print(
        f"\nbatch 16, w=2, d=5: median {np.median(t16):.2f} ms per call = "
        f"{16 / np.median(t16) * 1e3:,.0f} decisions/s (best {16 / t16.min() * 1e3:,.0f}/s; "
        f"batch 1: {1 / np.median(t) * 1e3:,.0f}/s)"
    )

    print("\nbatch 1, w=2:  depth | median ms | min ms | p90 ms")
    for depth in range(1, 6):
        policy = _policy(net, predictor, config, depth=depth)
        t = call_times(lambda policy=policy: policy.act(robot, humans), args.repeats)
        print(
            f"               {depth:5d} | {np.median(t):9.2f} | {t.min():6.2f} | {np.percentile(t, 90):6.2f}"
        )


if __name__ == "__main__":
    main()
