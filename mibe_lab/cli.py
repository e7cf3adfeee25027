"""``mibe-lab`` command line: evaluate a method, reproduce the shipped tables and figures, bench."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from mibe_lab import settings
from mibe_lab.config import PRESETS, SCENARIOS, scenario_config


def _evaluate(args: argparse.Namespace) -> int:
    from mibe_lab.evaluate import compute_metrics, format_table, run_episodes, save_metrics
    from mibe_lab.policies import METHODS, make_policy

    if args.method not in METHODS:
        raise ValueError(f"unknown method {args.method!r}; allowed: {list(METHODS)}")
    config = scenario_config(args.scenario)
    if args.checkpoint is not None:
        from mibe_lab.policies.loading import policy_from_checkpoint

        policy = policy_from_checkpoint(
            args.checkpoint,
            config,
            method=args.method,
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
    if not args.shield and (args.shield_horizon is not None or args.shield_margin is not None):
        raise ValueError("--shield-horizon and --shield-margin need --shield")
    if args.shield:
        from mibe_lab.config import ShieldConfig
        from mibe_lab.policies.shield import Shielded

        shield = {
            k: v
            for k, v in (("horizon_steps", args.shield_horizon), ("margin", args.shield_margin))
            if v is not None
        }
        policy = Shielded(policy, config, ShieldConfig(**shield))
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


def _train(args: argparse.Namespace) -> int:
    import dataclasses

    from mibe_lab.train.methods import run_config
    from mibe_lab.train.trainer import Trainer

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
        from mibe_lab.checkpoint import checkpoint_config, load_checkpoint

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
    trainer = Trainer(config, args.out, resume=args.resume, progress=not args.no_progress)
    summary = trainer.train()
    from mibe_lab.viz.curves import plot_learning_curve

    curve = plot_learning_curve(args.out)
    print(f"finished: {summary}" + (f"; learning curve {curve}" if curve else ""))
    return 0


def _ship(args: argparse.Namespace) -> int:
    from mibe_lab.train.ship import ship_run

    print(f"wrote {ship_run(args.run, args.scenario, args.method, checkpoint=args.checkpoint)}")
    return 0


def _check(out: Path, scenes: tuple[str, ...]) -> int:
    """``--check``: what in ``out`` differs from the shipped results (``mibe_lab.portability``)."""
    from mibe_lab.portability import compare_results, fingerprint, format_report, stored_fingerprint

    report = compare_results(out, scenes=scenes)
    if not report:
        raise ValueError(f"--out {out} holds no episodes_<scene>.csv to compare; run without --tables-only")
    text = format_report(report, fingerprint(), stored_fingerprint())
    (out / "check.md").write_text(text + "\n")
    print(f"{text}\n(written to {out / 'check.md'})")
    return 0


def _reproduce(args: argparse.Namespace) -> int:
    from mibe_lab.reproduce import reproduce

    if args.check and (args.only_new or args.retrain):
        raise ValueError(
            "--check compares a fresh evaluation with data/results: not with --only-new or --retrain"
        )
    if args.tables_only:
        if args.check:
            return _check(Path(args.out), tuple(args.scenes))
        from mibe_lab.tables import rewrite_tables

        rewrite_tables(Path(args.out), None if args.scenes == list(SCENARIOS) else tuple(args.scenes))
        return 0
    if args.address is not None and args.backend != "ray":
        raise ValueError(f"--address {args.address} needs --backend ray")
    try:
        if args.address is not None:  # a wrong address is an error before any work, or none
            from mibe_lab.cluster import check_address

            check_address(args.address)
        if args.retrain:
            from mibe_lab.retrain import retrain

            retrain(args.runs, jobs=args.jobs, backend=args.backend, address=args.address)
        episodes = args.episodes or settings.fast_or(500, 50)
        reproduce(
            Path(args.out),
            episodes=episodes,
            jobs=args.jobs,
            backend=args.backend,
            address=args.address,
            shield=args.shield,
            all_seeds=args.all_seeds,
            scenes=tuple(args.scenes),
            stored=Path(args.out) if args.only_new else None,
            only_new=args.only_new,
        )
    except ConnectionError as error:  # an unreachable --address
        print(f"mibe-lab: error: {error}", file=sys.stderr)
        return 2
    _store_paths_with_shipped_results(Path(args.out), tuple(args.scenes))
    return _check(Path(args.out), tuple(args.scenes)) if args.check else 0


def _store_paths_with_shipped_results(out: Path, scenes: tuple[str, ...]) -> None:
    """Beside the shipped results (``data/results``): their first batches' paths, this fingerprint.

    ``make test`` checks the shipped results against them (``mibe_lab.portability``).
    """
    from mibe_lab.portability import write_paths
    from mibe_lab.results import results_dir

    if out.resolve() != results_dir().resolve():
        return
    for scene in scenes:
        print(f"stored the first batches' paths: {write_paths(scene, out)}")


def _bench(args: argparse.Namespace) -> int:
    import runpy

    script = Path(__file__).resolve().parent.parent / "benchmarks" / "bench_sim.py"
    if not script.exists():
        print(f"benchmark script not found at {script}", file=sys.stderr)
        return 2
    runpy.run_path(str(script), run_name="__main__")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``mibe-lab``."""
    parser = argparse.ArgumentParser(prog="mibe-lab", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    ev = sub.add_parser("evaluate", help="run fixed-seed test episodes and print the metrics")
    ev.add_argument("--method", default="orca")
    ev.add_argument("--scenario", default="general_dense", choices=sorted(PRESETS))
    ev.add_argument("--episodes", type=int, default=500)
    ev.add_argument("--phase", default="test", choices=("train", "val", "test"))
    ev.add_argument("--seed", type=int, default=0, help="offsets the fixed episode seeds (0..9)")
    ev.add_argument("--json", type=Path, help="also write the metrics to this JSON file")
    ev.add_argument("--checkpoint", type=Path, help="trained checkpoint of a learned method")
    ev.add_argument("--planning-depth", type=int, default=None, help="tree-search depth d")
    ev.add_argument("--planning-width", type=int, default=None, help="tree-search width w")
    ev.add_argument(
        "--memory",
        choices=("window", "episode"),
        default="window",
        help="recurrent networks: rebuild the memory from the training window at every "
        "step (default) or carry it through the episode",
    )
    ev.add_argument(
        "--shield",
        action="store_true",
        help="wrap the policy in the safety shield (mibe_lab.policies.shield)",
    )
    ev.add_argument(
        "--shield-horizon",
        type=int,
        default=None,
        help="shield look-ahead in time steps (default: ShieldConfig)",
    )
    ev.add_argument(
        "--shield-margin",
        type=float,
        default=None,
        help="shield extra clearance in m (default: ShieldConfig)",
    )
    ev.set_defaults(func=_evaluate)

    tr = sub.add_parser("train", help="train a learned method (checkpoints; --resume continues)")
    tr.add_argument("--method", required=True)
    tr.add_argument("--scenario", default="general_dense", choices=sorted(PRESETS))
    tr.add_argument("--out", required=True, type=Path, help="run folder")
    tr.add_argument("--seed", type=int, default=0)
    tr.add_argument(
        "--resume",
        action="store_true",
        help="continue the run in --out with its own config (--episodes, --max-minutes "
        "and --num-envs may extend it)",
    )
    tr.add_argument("--episodes", type=int, default=None, help="training episodes (default 10000)")
    tr.add_argument("--max-minutes", type=float, default=None, help="stop after this wall time")
    tr.add_argument("--num-envs", type=int, default=None, help="episodes collected side by side")
    tr.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    tr.add_argument(
        "--no-multi-interaction",
        action="store_true",
        help="mibe ablation: plain GAT over robot/human states (no APG, no GRU)",
    )
    tr.add_argument(
        "--reward-kind",
        choices=("mibe", "mibe_position"),
        default=None,
        help="mibe ablation: mibe_position drops the direction reward (eq. 23 only)",
    )
    tr.add_argument(
        "--set",
        nargs="+",
        default=[],
        metavar="SECTION.FIELD=VALUE",
        help="override config fields, e.g. --set reward.apf_distance=centre train.lr=3e-4",
    )
    tr.set_defaults(func=_train)

    sp = sub.add_parser("ship", help="publish a finished run into data/ (small checkpoint + logs)")
    sp.add_argument("--run", required=True, type=Path)
    sp.add_argument("--scenario", required=True, choices=sorted(PRESETS))
    sp.add_argument(
        "--method",
        required=True,
        help="name to ship under: a method, an ablation (mibe_plain_position, ...) "
        "or a seed copy (mibe_seed1)",
    )
    sp.add_argument("--checkpoint", default="best.pt", help="which checkpoint of the run")
    sp.set_defaults(func=_ship)

    rp = sub.add_parser("reproduce", help="regenerate the result tables and figures")
    rp.add_argument("--out", default="out/reproduce", help="output folder")
    rp.add_argument(
        "--episodes", type=int, default=None, help="test episodes per scene (default 500; 50 in fast mode)"
    )
    rp.add_argument("--jobs", type=int, default=2, help="processes side by side (default 2)")
    rp.add_argument(
        "--scenes",
        nargs="+",
        choices=SCENARIOS,
        default=list(SCENARIOS),
        help="the scenes to evaluate (default: all; crowdnav_classic acts with the general_dense "
        "checkpoints); with --tables-only, the scenes to rebuild (default: those --out holds)",
    )
    rp.add_argument(
        "--retrain",
        action="store_true",
        help="first train every run of the equal-experience plan (mibe_lab.retrain.PLAN: "
        "54 runs of 10,000 episodes; resumable) into data/checkpoints, then "
        "evaluate those checkpoints",
    )
    rp.add_argument(
        "--shield",
        action="store_true",
        help="also evaluate every method of both scenes inside the safety shield (table_shield_<scene>)",
    )
    rp.add_argument(
        "--all-seeds",
        action="store_true",
        help="evaluate the extra training seeds' checkpoints too (default: take their "
        "rows from data/results where the weights are unchanged)",
    )
    rp.add_argument(
        "--only-new",
        action="store_true",
        help="evaluate only the checkpoints whose rows --out does not hold for the same weights "
        "(a campaign's results as its runs ship); the reused rows the figures show re-run "
        "their first batch, which must repeat the stored outcomes",
    )
    rp.add_argument(
        "--check",
        action="store_true",
        help="then print, per scene, how many outcomes, times and separations differ from "
        "data/results and which table cells move (with --tables-only: compare --out as it is)",
    )
    rp.add_argument(
        "--tables-only",
        action="store_true",
        help="rebuild the tables in --out from its stored metrics, without evaluating",
    )
    rp.add_argument("--runs", type=Path, default=Path("runs/retrain"), help="run folders of --retrain")
    rp.add_argument(
        "--backend",
        choices=("local", "ray"),
        default="local",
        help="local: processes on this machine (default); ray: one Ray task per run and "
        "per evaluation (pip install -e '.[cluster]'; see environment.md)",
    )
    rp.add_argument(
        "--address",
        default=None,
        help="with --backend ray: the cluster to join (auto, HOST:PORT or ray://HOST:PORT); "
        "default: start a local Ray with --jobs CPUs",
    )
    rp.set_defaults(func=_reproduce)

    bn = sub.add_parser("bench", help="simulator throughput benchmark")
    bn.set_defaults(func=_bench)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``mibe-lab`` console script."""
    args = build_parser().parse_args(argv)
    try:
        settings.DATA_DIR  # noqa: B018 -- a wrong MIBE_LAB_DATA is an error of every command
        return args.func(args)
    except ValueError as error:
        print(f"mibe-lab: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
