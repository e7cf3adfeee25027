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

A real run also spends time on its imitation warm start (the methods whose authors used one) and
on its validations (every ``eval_interval`` episodes, ``val_episodes`` crowds, with tree search
where the recipe validates with it). ``--full`` measures both: the imitation on ``--imitation-sample``
demonstration episodes, scaled to the recipe's count (collection and epochs grow with the demos),
and one validation, times the run's validations. It prints the whole run's projection beside the
shipped run's ``wall_s`` of the same method and scene (``data/checkpoints``), and the campaign's
CPU-hours for the methods and scenes benchmarked (three seeds each; the ablation networks are not
covered).
"""

from __future__ import annotations

import argparse
import csv
import shutil
import tempfile
import time
from pathlib import Path

import torch

from mibe_lab import settings
from mibe_lab.train.methods import default_config, uses_imitation
from mibe_lab.train.plan import PROTOCOL_EPISODES
from mibe_lab.train.trainer import Trainer

SEEDS_PER_METHOD = 3
TARGET_MINUTES = {"mibe": 25.0, "sarl": 20.0, "lstm_rl": 20.0}


def bench(method: str, scene: str, episodes: int, warmup: int) -> dict[str, float]:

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


def overheads(method: str, scene: str, imitation_sample: int) -> dict[str, float]:
    """Seconds a whole run spends on imitation (scaled to the recipe's count) and on validations."""
    out = Path(tempfile.mkdtemp(prefix=f"bench_full_{method}_"))
    try:
        recipe = default_config(method, scene, 0)
        t = recipe.train
        imitation = 0.0
        if uses_imitation(method) and t.imitation_episodes > 0:
            sample = min(imitation_sample, t.imitation_episodes)
            sampled = default_config(method, scene, 0, imitation_episodes=sample)
            trainer = Trainer(sampled, out, progress=False)
            start = time.perf_counter()
            trainer.imitate()
            imitation = (time.perf_counter() - start) * t.imitation_episodes / sample
        trainer = Trainer(recipe, out / "val", progress=False)
        trainer.out.mkdir(parents=True, exist_ok=True)
        start = time.perf_counter()
        trainer.validate()
        validation = time.perf_counter() - start
    finally:
        shutil.rmtree(out, ignore_errors=True)
    return {"imitation_s": imitation, "validation_s": validation * (PROTOCOL_EPISODES // t.eval_interval)}


def shipped_minutes(method: str, scene: str) -> float | None:
    """The shipped run's whole wall time (imitation and validations included), minutes."""
    log = settings.DATA_DIR / "checkpoints" / scene / f"{method}_train_log.csv"
    if not log.exists():
        return None
    rows = list(csv.DictReader(log.open()))
    return float(rows[-1]["wall_s"]) / 60 if rows else None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=300)
    parser.add_argument("--warmup", type=int, default=100)
    parser.add_argument("--methods", nargs="+", default=["mibe", "sarl", "lstm_rl", "cadrl", "rgl", "sg_dqn"])
    parser.add_argument("--scenes", nargs="+", default=["general_dense"])
    parser.add_argument("--full", action="store_true", help="add imitation and validation to the projection")
    parser.add_argument("--imitation-sample", type=int, default=200, help="demonstration episodes timed")
    args = parser.parse_args()
    torch.set_num_threads(1)
    if args.episodes < 1 or args.warmup < 1:
        parser.error(f"--episodes {args.episodes} and --warmup {args.warmup} must be >= 1")
    extra = f" {'imit. min':>9} {'val. min':>8} {'run min':>7} {'shipped':>7}" if args.full else ""
    print(
        f"{'method':8} {'scene':14} {'ep/min':>8} {'steps/s':>8} {'upd/s':>7} {'upd/ep':>7} "
        f"{'10k ep (min)':>12} {'target':>7}{extra}"
    )
    campaign = 0.0
    for scene in args.scenes:
        for method in args.methods:
            r = bench(method, scene, args.episodes, args.warmup)
            target = TARGET_MINUTES.get(method) if scene == "general_dense" else None
            line = (
                f"{method:8} {scene:14} {r['episodes_per_min']:8.0f} {r['steps_per_s']:8.0f} "
                f"{r['updates_per_s']:7.1f} {r['updates_per_episode']:7.2f} "
                f"{r['minutes_for_protocol']:12.1f} {'' if target is None else f'<= {target:.0f}':>7}"
            )
            if args.full:
                o = overheads(method, scene, args.imitation_sample)
                run = r["minutes_for_protocol"] + (o["imitation_s"] + o["validation_s"]) / 60
                campaign += SEEDS_PER_METHOD * run / 60
                shipped = shipped_minutes(method, scene)
                line += (
                    f" {o['imitation_s'] / 60:9.1f} {o['validation_s'] / 60:8.1f} {run:7.1f} "
                    f"{'-' if shipped is None else f'{shipped:.1f}':>7}"
                )
            print(line, flush=True)
    if args.full:
        print(
            f"campaign projection for these methods and scenes, {SEEDS_PER_METHOD} seeds each: "
            f"{campaign:.1f} CPU-hours (the ablation networks not included)"
        )


if __name__ == "__main__":
    main()
