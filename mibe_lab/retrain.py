"""Retrain every shipped checkpoint: the plan of training runs, run side by side, resumable.

``mibe-lab reproduce --retrain`` (or ``python -m mibe_lab.retrain``) works through ``PLAN``: each
run trains into ``runs/retrain/<scene>_<name>_s<seed>`` with a wall-time budget, then ships its best
validation checkpoint as ``data/checkpoints/<scene>/<name>.pt``. Runs go ``jobs`` at a time (one
torch thread each; on a 2-core laptop use 2). Interrupt it whenever: a rerun resumes each unfinished
run from its ``last.pt`` (the wall-time budget counts across resumes) and skips runs marked done.

Names: a method (``cadrl`` ... ``mibe``), an ablation network (``train.methods.ABLATIONS``), or a
seed copy ``<method>_seed<k>`` (the 3-seed spread of MIBE and SG-DQN on ``general_dense``).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from mibe_lab.train.methods import ABLATIONS, LEARNED_METHODS, method_of, shipped_base

DONE = "shipped.txt"
"""Marker written into a run folder once its checkpoint is shipped."""


@dataclass(frozen=True)
class RunSpec:
    """One training run of the plan."""

    scene: str
    name: str
    """Shipped name: a method, an ablation network or ``<method>_seed<k>``."""
    minutes: float
    """Wall-time budget of the run (2 runs side by side on 2 cores)."""
    seed: int = 0

    @property
    def method(self) -> str:
        """The learned method this run trains."""
        return method_of(self.name)

    def train_args(self, runs: Path) -> list[str]:
        """Arguments of ``mibe-lab train`` for this run (``--resume`` added when resuming)."""
        args = ["train", "--method", self.method, "--scenario", self.scene, "--seed", str(self.seed),
                "--out", str(self.folder(runs)), "--max-minutes", str(self.minutes), "--no-progress"]
        base = shipped_base(self.name)
        if base in ABLATIONS:
            multi_interaction, kind = ABLATIONS[base]
            if not multi_interaction:
                args.append("--no-multi-interaction")
            args += ["--reward-kind", kind]
        return args

    def folder(self, runs: Path) -> Path:
        """The run folder."""
        return runs / f"{self.scene}_{self.name}_s{self.seed}"


BASELINE_MINUTES = 12.0
MIBE_MINUTES = 15.0
MIBE_DENSE_MINUTES = 25.0
PLAN: tuple[RunSpec, ...] = (
    *(RunSpec(scene, m, BASELINE_MINUTES)
      for scene in ("general_dense", "dense") for m in LEARNED_METHODS if m != "mibe"),
    RunSpec("general_dense", "mibe", MIBE_MINUTES),
    RunSpec("dense", "mibe", MIBE_DENSE_MINUTES),
    *(RunSpec(scene, name, MIBE_MINUTES if scene == "general_dense" else MIBE_DENSE_MINUTES)
      for scene in ("general_dense", "dense") for name in ABLATIONS if name != "mibe"),
    *(RunSpec("general_dense", f"{m}_seed{k}", MIBE_MINUTES if m == "mibe" else BASELINE_MINUTES,
              seed=k) for m in ("mibe", "sg_dqn") for k in (1, 2)),
)
"""Every shipped checkpoint: 6 methods x 2 scenes, 3 ablation networks x 2 scenes, 2 extra seeds
of MIBE and SG-DQN on general_dense (22 runs, ~5.5 h of training: ~2.8 h on 2 cores with
``jobs=2``). The ablation networks train as long as MIBE-DRL on their scene."""


def run_one(spec: RunSpec, runs: Path, log=print, data_dir: Path | None = None) -> Path:
    """Train (or resume) ``spec`` and ship it into ``data_dir`` (default ``settings.DATA_DIR``)."""
    from mibe_lab.train.ship import ship_run

    folder = spec.folder(runs)
    if (folder / DONE).exists():
        log(f"skip {folder.name}: already shipped")
        return Path((folder / DONE).read_text().strip())
    args = spec.train_args(runs)
    if (folder / "last.pt").exists():
        args.append("--resume")
    folder.mkdir(parents=True, exist_ok=True)
    log(f"start {folder.name}: mibe-lab {' '.join(args)}")
    start = time.perf_counter()
    with (folder / "train.out").open("a") as out:
        code = subprocess.call([sys.executable, "-m", "mibe_lab.cli", *args], stdout=out,
                               stderr=subprocess.STDOUT)
    if code != 0:
        raise RuntimeError(f"training {folder.name} failed (exit {code}); see {folder / 'train.out'}")
    target = ship_run(folder, spec.scene, spec.name, data_dir=data_dir)
    (folder / DONE).write_text(f"{target}\n")
    log(f"done {folder.name} in {(time.perf_counter() - start) / 60:.1f} min -> {target}")
    return target


def select(plan: tuple[RunSpec, ...], runs: Path, only: list[str] | None) -> list[RunSpec]:
    """The runs of ``plan`` whose folder name equals an entry of ``only``, in ``only``'s order."""
    if only is None:
        return list(plan)
    by_name = {s.folder(runs).name: s for s in plan}
    unknown = [name for name in only if name not in by_name]
    if unknown:
        raise ValueError(f"runs {unknown} are not in the plan; allowed: {list(by_name)}")
    return [by_name[name] for name in only]


def retrain(runs: Path = Path("runs/retrain"), jobs: int = 2,
            plan: tuple[RunSpec, ...] = PLAN, only: list[str] | None = None,
            data_dir: Path | None = None) -> list[Path]:
    """Run ``plan`` (or the named runs of it, in that order), ``jobs`` at a time."""
    if jobs < 1:
        raise ValueError(f"jobs={jobs!r}; must be >= 1")
    todo = select(plan, runs, only)
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        return list(pool.map(
            lambda s: run_one(s, runs, log=lambda m: print(m, flush=True), data_dir=data_dir), todo))


def main(argv: list[str] | None = None) -> int:
    """``python -m mibe_lab.retrain [--runs DIR] [--jobs N] [--only RUN ...]``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=Path, default=Path("runs/retrain"))
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--only", nargs="+", default=None,
                        help="run folder names to run, in this order (default: the whole plan)")
    args = parser.parse_args(argv)
    retrain(args.runs, args.jobs, only=args.only)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
