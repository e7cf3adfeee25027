"""Training throughput per method and scene: episodes per minute and gradient updates per second.

Run: ``python benchmarks/bench_train.py [--episodes 300] [--methods mibe sarl ...] [--scenes ...]``.
Each method trains ``--episodes`` episodes from scratch on one torch thread with its default recipe
(no imitation warm start, no validation, so the figures are the RL loop alone: acting, stepping,
storing and updating), after ``--warmup`` episodes that are not timed. Prints, per method and scene,
episodes/min, environment steps/s, updates/s and the projected minutes for the protocol's 10,000
episodes (``mibe_lab.train.plan.PROTOCOL_EPISODES``), with the targets of the campaign beside them:
MIBE-DRL <= 25 min on general_dense, SARL and LSTM-RL <= 20 min.

Early episodes explore more (epsilon 0.5) and last longer than late ones, so the projection is
pessimistic; the shipped ``train_log.csv`` files give the whole-run figure (``wall_s`` column).
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from pathlib import Path

TARGET_MINUTES = {"mibe": 25.0, "sarl": 20.0, "lstm_rl": 20.0}


def bench(method: str, scene: str, episodes: int, warmup: int) -> dict[str, float]:
    from mibe_lab.train.methods import default_config
    from mibe_lab.train.plan import PROTOCOL_EPISODES
    from mibe_lab.train.trainer import Trainer

    out = Path(tempfile.mkdtemp(prefix=f"bench_{method}_"))
    try:
        config = default_config(
            method,
            scene,
            0,
            episodes=warmup,
            imitation_episodes=0,
            eval_interval=10**9,
            checkpoint_interval=10**9,
        )
        trainer = Trainer(config, out, progress=False)
        trainer.validate = lambda: {}  # the loop alone: no validation episodes
        trainer.train()
        before = dict(trainer.counters)
        trainer.config = default_config(
            method,
            scene,
            0,
            episodes=warmup + episodes,
            imitation_episodes=0,
            eval_interval=10**9,
            checkpoint_interval=10**9,
        )
        start = time.perf_counter()
        trainer.train()
        wall = time.perf_counter() - start
    finally:
        shutil.rmtree(out, ignore_errors=True)
    done = trainer.counters["episodes"] - before["episodes"]
    steps = trainer.counters["env_steps"] - before["env_steps"]
    updates = trainer.counters["updates"] - before["updates"]
    per_min = done / wall * 60
    return {
        "episodes_per_min": per_min,
        "steps_per_s": steps / wall,
        "updates_per_s": updates / wall,
        "updates_per_episode": updates / max(done, 1),
        "minutes_for_protocol": PROTOCOL_EPISODES / per_min,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=300)
    parser.add_argument("--warmup", type=int, default=100)
    parser.add_argument("--methods", nargs="+", default=["mibe", "sarl", "lstm_rl", "cadrl", "rgl", "sg_dqn"])
    parser.add_argument("--scenes", nargs="+", default=["general_dense"])
    args = parser.parse_args()
    if args.episodes < 1 or args.warmup < 1:
        parser.error(f"--episodes {args.episodes} and --warmup {args.warmup} must be >= 1")
    print(
        f"{'method':8} {'scene':14} {'ep/min':>8} {'steps/s':>8} {'upd/s':>7} {'upd/ep':>7} "
        f"{'10k ep (min)':>12} {'target':>7}"
    )
    for scene in args.scenes:
        for method in args.methods:
            r = bench(method, scene, args.episodes, args.warmup)
            target = TARGET_MINUTES.get(method) if scene == "general_dense" else None
            print(
                f"{method:8} {scene:14} {r['episodes_per_min']:8.0f} {r['steps_per_s']:8.0f} "
                f"{r['updates_per_s']:7.1f} {r['updates_per_episode']:7.2f} "
                f"{r['minutes_for_protocol']:12.1f} {'' if target is None else f'<= {target:.0f}':>7}",
                flush=True,
            )


if __name__ == "__main__":
    main()
