"""Where a training step's time goes, per method: the update's phases and the collection's decision.

Run: ``python benchmarks/bench_update.py [--methods mibe sarl ...] [--cpu avx2]``.
Each method trains ``--fill`` episodes with its default recipe (one torch thread, no imitation, no
validation) so that its replay buffer holds real windows, then times, as medians over short windows
(``mibe_lab.cli.bench.timeit``):

* ``update``: one whole ``Trainer.update`` (sample, TD loss, backward, Adam; the state predictor's
  step for the Q networks);
* its phases: ``sample`` (a minibatch of replay windows), ``forward`` (the TD loss: every network
  pass it needs), ``backward``, ``adam`` (``optimizer.step``) and ``predictor`` (the state
  predictor's loss, backward and step);
* ``act``: the value-lookahead methods' ``r + gamma_bar V(s')`` over 81 actions for the
  ``num_envs`` crowds of collection (``lookahead_values``), where they spend most of a run.

Last, ``matmul``: torch's single-thread GFLOP/s at the shapes these networks multiply (MIBE-DRL's
embeddings and GRU at batch 100, SARL's lookahead layer), the ceiling the update's matrix work runs
against. With ``bench_train.py``'s counts (updates per episode, decisions per episode) these give where a
run's minutes go; ``bench_train.py`` gives the whole run's projection.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import torch

from mibe_lab.cli.bench import CPUS, check_cpu, cpu_report, timeit, use_cpu
from mibe_lab.sim.crowd import CrowdSim
from mibe_lab.train.losses import predictor_loss, td_loss
from mibe_lab.train.methods import default_config
from mibe_lab.train.trainer import Trainer

METHODS = ("mibe", "sarl", "lstm_rl", "cadrl", "rgl", "sg_dqn")


def filled_trainer(method: str, scene: str, fill: int, out: Path) -> Trainer:
    """A trainer of ``method`` whose replay buffer holds ``fill`` episodes of its own collection."""
    config = default_config(
        method, scene, 0, episodes=fill, imitation_episodes=0, eval_interval=10**9, checkpoint_interval=10**9
    )
    trainer = Trainer(config, out, progress=False)
    trainer.validate = lambda: {}
    trainer.train()
    return trainer


def phases(trainer: Trainer, min_time: float) -> dict[str, float]:
    """Milliseconds per call of the update and of each of its phases."""
    t = trainer.config.train
    batch = trainer.replay.sample(t.batch_size, trainer.rng)

    def forward() -> torch.Tensor:
        return td_loss(trainer.net, trainer.target, batch, trainer.gamma_bar, t.loss)

    def forward_backward() -> None:
        trainer.optimizer.zero_grad()
        forward().backward()

    times = {
        "update": timeit(trainer.update, min_time),
        "sample": timeit(lambda: trainer.replay.sample(t.batch_size, trainer.rng), min_time),
        "forward": timeit(forward, min_time),
    }
    times["backward"] = timeit(forward_backward, min_time) - times["forward"]
    times["adam"] = timeit(trainer.optimizer.step, min_time)
    if trainer.predictor is not None:

        def predictor_step() -> None:
            trainer.predictor_optimizer.zero_grad()
            predictor_loss(trainer.predictor, batch).backward()
            trainer.predictor_optimizer.step()

        times["predictor"] = timeit(predictor_step, min_time)
    act = acting(trainer)
    if act is not None:
        times["act"] = timeit(act, min_time)
    return {k: v * 1e3 for k, v in times.items()}


def acting(trainer: Trainer) -> Any:
    """The value-lookahead over 81 actions for collection's crowds (None for the Q networks)."""
    if trainer.is_q:
        return None
    c = trainer.config
    sim = CrowdSim(c.env, c.train.num_envs)
    sim.reset(np.arange(c.train.num_envs) + 10**6)
    robot, humans = sim.robot.copy(), sim.humans.copy()

    def act() -> None:
        with torch.no_grad():
            trainer.policy.lookahead_values(robot, humans)

    return act


MATMUL_SHAPES = ((2400, 64, 64), (600, 64, 192), (6480, 150, 100))
"""``(m, k, n)``: MIBE-DRL's embedding layer (100 windows x 4 steps x 6 nodes), its GRU's gates
(600 sequences), SARL's second layer over 81 actions x 16 crowds x 5 humans."""


def matmul_rates(min_time: float) -> dict[tuple[int, int, int], float]:
    """GFLOP/s of one ``(m, k) @ (k, n)`` float32 product per shape of ``MATMUL_SHAPES``."""
    rates = {}
    for m, k, n in MATMUL_SHAPES:
        a, b = torch.randn(m, k), torch.randn(k, n)
        rates[(m, k, n)] = 2 * m * k * n / timeit(lambda a=a, b=b: a @ b, min_time) / 1e9
    return rates


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--methods", nargs="+", default=list(METHODS), choices=METHODS)
    parser.add_argument("--scene", default="general_dense")
    parser.add_argument("--fill", type=int, default=20, help="episodes collected before timing")
    parser.add_argument("--min-time", type=float, default=1.0, help="seconds per timed figure")
    parser.add_argument("--cpu", choices=tuple(CPUS), default="native", help="act as this CPU")
    args = parser.parse_args(argv)
    use_cpu(args.cpu, [__file__, *(sys.argv[1:] if argv is None else argv)])
    check_cpu(args.cpu)
    torch.set_num_threads(1)
    print(cpu_report())
    for method in args.methods:
        out = Path(tempfile.mkdtemp(prefix=f"bench_update_{method}_"))
        try:
            trainer = filled_trainer(method, args.scene, args.fill, out)
            times = phases(trainer, args.min_time)
            print(f"{method:8s} " + "  ".join(f"{k} {v:.2f} ms" for k, v in times.items()))
        finally:
            shutil.rmtree(out, ignore_errors=True)
    rates = matmul_rates(args.min_time)
    print("matmul GFLOP/s " + "  ".join(f"{m}x{k}x{n} {r:.1f}" for (m, k, n), r in rates.items()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
