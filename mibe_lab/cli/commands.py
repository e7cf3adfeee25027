"""What each ``mibe-lab`` command does, given its parsed arguments (``mibe_lab.cli`` parses them)."""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

from mibe_lab import settings
from mibe_lab.checkpoint import checkpoint_config, load_checkpoint
from mibe_lab.cli import bench
from mibe_lab.config import SCENARIOS, scenario_config, shield_config
from mibe_lab.evaluate import compute_metrics, format_table, run_episodes, save_metrics
from mibe_lab.policies import METHODS, make_policy
from mibe_lab.policies.loading import sensed_humans
from mibe_lab.policies.shield import Shielded
from mibe_lab.results import shield_targets
from mibe_lab.results.files import results_dir
from mibe_lab.results.portability import (
    compare_results,
    fingerprint,
    format_report,
    stored_fingerprint,
    write_paths,
)
from mibe_lab.results.reproduce import Mapper, reproduce
from mibe_lab.results.tables import rewrite_tables
from mibe_lab.train.methods import run_config
from mibe_lab.train.plan import PLAN, Backend, local_pool, retrain, select
from mibe_lab.train.ship import ship_run
from mibe_lab.train.status import print_status, status
from mibe_lab.train.trainer import Trainer
from mibe_lab.viz.curves import plot_learning_curve


def evaluate_command(args: argparse.Namespace) -> int:
    """``mibe-lab evaluate``: fixed-seed episodes of one method, its metrics printed."""
    if args.method not in METHODS:
        raise ValueError(f"unknown method {args.method!r}; allowed: {list(METHODS)}")
    config = scenario_config(args.scenario)
    if getattr(args, "human_mode", None) is not None:
        config = dataclasses.replace(config, human_mode=args.human_mode)
    if getattr(args, "robot_visible", False):
        config = dataclasses.replace(config, robot_visible=True)
    if config.real:  # the robot sees as many pedestrians as its policy was made for
        config = dataclasses.replace(
            config, num_circle_humans=sensed_humans(args.method, config, args.checkpoint), num_square_humans=0
        )
    if args.checkpoint is not None:
        policy = make_policy(
            args.method,
            config,
            checkpoint=args.checkpoint,
            planning_depth=args.planning_depth,
            planning_width=args.planning_width,
            memory=args.memory,
        )
    elif args.method != "orca":
        raise ValueError(
            f"method {args.method!r} is learned: pass --checkpoint PATH "
            "(e.g. data/checkpoints/<scene>/<method>.pt or runs/NAME/best.pt)"
        )
    else:
        policy = make_policy(args.method, config)
    given = (
        ("horizon_steps", args.shield_horizon),
        ("margin", args.shield_margin),
        ("fallback", getattr(args, "shield_fallback", None)),
    )
    if not args.shield and any(v is not None for _, v in given):
        raise ValueError("--shield-horizon, --shield-margin and --shield-fallback need --shield")
    if args.shield:
        shield = {k: v for k, v in given if v is not None}
        policy = Shielded(policy, config, dataclasses.replace(shield_config(args.scenario), **shield))
    records = run_episodes(policy, config, args.episodes, phase=args.phase, seed=args.seed)
    metrics = compute_metrics(records)
    metrics.update(method=args.method, scenario=args.scenario, phase=args.phase, seed=args.seed)
    if args.shield:
        metrics.update(shield=vars(policy.config).copy(), shield_stats=policy.stats())
        print(f"shield {policy.config}: {policy.stats()}")
    print(f"{args.method} on {args.scenario}, {args.episodes} {args.phase} episodes (seed {args.seed})")
    print(format_table({args.method: metrics}))
    if args.json:
        save_metrics(metrics, args.json)
        print(f"wrote {args.json}")
    return 0


def train_command(args: argparse.Namespace) -> int:
    """``mibe-lab train``: train (or resume) one run into ``--out``, then draw its learning curve."""
    overrides = {
        k: v
        for k, v in (
            ("episodes", args.episodes),
            ("max_minutes", args.max_minutes),
            ("num_envs", args.num_envs),
        )
        if v is not None
    }
    if args.resume and args.set:
        raise ValueError(
            f"--set {' '.join(args.set)} with --resume: a resumed run keeps its config "
            "(only --episodes, --max-minutes and --num-envs may change)"
        )
    if args.resume:
        # the run's own config, with only the budget flags given here changed

        stored = checkpoint_config(load_checkpoint(args.out / "last.pt", method=args.method))
        config = dataclasses.replace(stored, train=dataclasses.replace(stored.train, **overrides))
    else:
        config = run_config(
            args.method,
            args.scenario,
            args.seed,
            multi_interaction=not args.no_multi_interaction,
            reward_kind=args.reward_kind,
            budget=overrides,
            set_items=args.set,
        )
    if args.print_config:
        print(config.to_json())
        return 0
    trainer = Trainer(config, args.out, resume=args.resume, progress=not args.no_progress)
    summary = trainer.train()

    curve = plot_learning_curve(args.out)
    print(f"finished: {summary}" + (f"; learning curve {curve}" if curve else ""))
    return 0


def ship_command(args: argparse.Namespace) -> int:
    """``mibe-lab ship``: publish a finished run into ``data/``."""
    print(f"wrote {ship_run(args.run, args.scenario, args.method, checkpoint=args.checkpoint)}")
    return 0


def check(out: Path, scenes: tuple[str, ...]) -> int:
    """``--check``: what in ``out`` differs from the shipped results (``mibe_lab.results.portability``)."""
    report = compare_results(out, scenes=scenes)
    if not report:
        raise ValueError(f"--out {out} holds no episodes_<scene>.csv to compare; run without --tables-only")
    text = format_report(report, fingerprint(), stored_fingerprint())
    (out / "check.md").write_text(text + "\n")
    print(f"{text}\n(written to {out / 'check.md'})")
    return 0


def reproduce_command(args: argparse.Namespace) -> int:
    """``mibe-lab reproduce``: evaluate every shipped checkpoint and write the tables."""
    if args.check and (args.only_new or args.retrain):
        raise ValueError(
            "--check compares a fresh evaluation with data/results: not with --only-new or --retrain"
        )
    if args.tables_only:
        if args.check:
            return check(Path(args.out), tuple(args.scenes))

        rewrite_tables(Path(args.out), None if args.scenes == list(SCENARIOS) else tuple(args.scenes))
        return 0
    try:
        backend, mapper = backends(args)
        if args.retrain:
            retrain(args.runs, jobs=args.jobs, backend=backend)
        episodes = args.episodes or settings.fast_or(500, 50)
        reproduce(
            Path(args.out),
            episodes=episodes,
            jobs=args.jobs,
            mapper=mapper,
            shield=args.shield,
            all_seeds=args.all_seeds,
            scenes=tuple(args.scenes),
            stored=Path(args.out) if args.only_new else None,
            only_new=args.only_new,
        )
        if args.shield:  # every shipped seed behind its scene's shield: shield_targets.md
            scenes = tuple(s for s in args.scenes if s in shield_targets.SCENES)
            shield_targets.run_targets(scenes, jobs=args.jobs, folder=Path(args.out), episodes=episodes)
    except ConnectionError as error:  # an unreachable --address
        print(f"mibe-lab: error: {error}", file=sys.stderr)
        return 2
    store_paths_with_shipped_results(Path(args.out), tuple(args.scenes))
    return check(Path(args.out), tuple(args.scenes)) if args.check else 0


def backends(args: argparse.Namespace) -> tuple[Backend, Mapper | None]:
    """The plan's backend and the evaluations' mapper that ``--backend`` / ``--address`` name."""
    if args.address is not None and args.backend != "ray":
        raise ValueError(f"--address {args.address} needs --backend ray")
    if args.backend == "local":
        return local_pool, None
    from mibe_lab.train.cluster import check_address, ray_backend, ray_mapper  # the cluster extra

    if args.address is not None:  # a wrong address is an error before any work, or none
        check_address(args.address)
    return ray_backend(args.address), ray_mapper(args.address, args.jobs)


def retrain_command(args: argparse.Namespace) -> int:
    """``mibe-lab retrain``: the equal-experience plan, or where each run of it stands."""
    if args.status:
        print_status(status(tuple(select(PLAN, args.runs, args.only)), args.runs))
        return 0
    try:
        backend, _ = backends(args)
        retrain(args.runs, args.jobs, only=args.only, backend=backend)
    except ConnectionError as error:  # an unreachable --address
        print(f"mibe-lab: error: {error}", file=sys.stderr)
        return 2
    return 0


def store_paths_with_shipped_results(out: Path, scenes: tuple[str, ...]) -> None:
    """Beside the shipped results (``data/results``): their first batches' paths, this fingerprint.

    ``make test`` checks the shipped results against them (``mibe_lab.results.portability``).
    """
    if out.resolve() != results_dir().resolve():
        return
    for scene in scenes:
        print(f"stored the first batches' paths: {write_paths(scene, out)}")


def bench_command(args: argparse.Namespace) -> int:
    """``mibe-lab bench``: this machine's speed beside CrowdNav's and the targets (``cli.bench``)."""
    return bench.main(["--cpu", args.cpu, *(["--quick"] if args.quick else [])])
