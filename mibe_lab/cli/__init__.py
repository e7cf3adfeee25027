"""``mibe-lab`` command line: evaluate, train, ship, retrain the plan, reproduce the tables, bench."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from mibe_lab import settings
from mibe_lab.cli import commands
from mibe_lab.config import HUMAN_MODES, PRESETS, REAL_SCENES, SCENARIOS, SHIELD_FALLBACKS


def add_backend(parser: argparse.ArgumentParser, what: str) -> None:
    """``--backend`` and ``--address`` for a command whose work may go to Ray."""
    parser.add_argument(
        "--backend",
        choices=("local", "ray"),
        default="local",
        help=f"local: processes on this machine (default); ray: one Ray task per {what} "
        "(pip install -e '.[cluster]'; see environment.md)",
    )
    parser.add_argument(
        "--address",
        default=None,
        help="with --backend ray: the cluster to join (auto, HOST:PORT or ray://HOST:PORT); "
        "default: start a local Ray with --jobs CPUs",
    )


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``mibe-lab``."""
    parser = argparse.ArgumentParser(prog="mibe-lab", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    ev = sub.add_parser("evaluate", help="run fixed-seed test episodes and print the metrics")
    ev.add_argument("--method", default="orca")
    ev.add_argument("--scenario", default="general_dense", choices=sorted(PRESETS) + list(REAL_SCENES))
    ev.add_argument(
        "--human-mode",
        choices=HUMAN_MODES,
        default=None,
        help="real scenes: replay the recorded people (default) or seed ORCA humans from them",
    )
    ev.add_argument(
        "--robot-visible",
        action="store_true",
        help="real scenes in orca mode: the ORCA humans see the robot and avoid it",
    )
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
        help="shield look-ahead in time steps (default: the scene's, mibe_lab.config.shield_config)",
    )
    ev.add_argument(
        "--shield-margin",
        type=float,
        default=None,
        help="shield extra clearance in m (default: the scene's)",
    )
    ev.add_argument(
        "--shield-fallback",
        choices=SHIELD_FALLBACKS,
        default=None,
        help="where nothing passes: the widest gap or the latest contact (default: the scene's)",
    )
    ev.set_defaults(func=commands.evaluate_command)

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
    tr.add_argument(
        "--print-config",
        action="store_true",
        help="print the full config this run trains with (the package defaults, the method's "
        "recipe, fast mode, --set; with --resume the run's own) and exit",
    )
    tr.set_defaults(func=commands.train_command)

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
    sp.set_defaults(func=commands.ship_command)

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
        help="first train every run of the equal-experience plan (mibe_lab.train.plan.PLAN: "
        "54 runs of 10,000 episodes; resumable) into data/checkpoints, then "
        "evaluate those checkpoints",
    )
    rp.add_argument(
        "--shield",
        action="store_true",
        help="also evaluate every method inside the safety shield (table_shield_<scene>) and every "
        "shipped seed against its targets (shield_targets.md)",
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
    add_backend(rp, "run and per evaluation")
    rp.set_defaults(func=commands.reproduce_command)

    rt = sub.add_parser(
        "retrain", help="train every run of the equal-experience plan into data/checkpoints (resumable)"
    )
    rt.add_argument("--runs", type=Path, default=Path("runs/retrain"), help="run folders")
    rt.add_argument(
        "--jobs",
        type=int,
        default=2,
        help="runs side by side (with --backend ray and no --address: Ray's CPUs)",
    )
    rt.add_argument(
        "--only",
        nargs="+",
        default=None,
        help="run folder names to run, in this order (default: the whole plan)",
    )
    rt.add_argument("--status", action="store_true", help="print where each run of the plan stands and exit")
    add_backend(rt, "run")
    rt.set_defaults(func=commands.retrain_command)

    bn = sub.add_parser("bench", help="this machine's speed beside CrowdNav's and the targets")
    bn.add_argument("--cpu", choices=("native", "avx2"), default="native", help="act as this CPU")
    bn.add_argument("--quick", action="store_true", help="shorter timings (noisier)")
    bn.set_defaults(func=commands.bench_command)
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
