"""Retrain every shipped checkpoint under the equal-experience protocol: the plan, run side by side.

``mibe-lab retrain`` (or ``mibe-lab reproduce --retrain``) works through ``PLAN``: each
run trains into ``runs/retrain/<scene>_<name>_s<seed>`` for a stated number of *episodes* (the same
for every method, ``PROTOCOL_EPISODES``) with the package's one update ratio
(``TrainConfig.updates_per_step`` over ``num_envs``), then ships its best validation checkpoint as
``data/checkpoints/<scene>/<name>.pt`` (``settings.DATA_DIR``: every shipped checkpoint is one of
this plan's, so the tables never mix two protocols; ``MIBE_LAB_DATA`` ships a campaign of your own
into another data root). Runs go
``jobs`` at a time (one torch thread each; on a 2-core laptop use 2). Interrupt it whenever: a rerun
resumes each unfinished run from its ``last.pt`` and skips runs marked done. Where the runs go is
the ``backend`` argument: ``local_pool`` (this machine), or ``mibe_lab.train.cluster.ray_backend``
(``--backend ray``: Ray tasks on a cluster or a local Ray, the ``cluster`` extra) with the same
resume rules. This module never imports the Ray backend; the backend imports the plan.

Names (``mibe_lab.naming``): a method (``cadrl`` ... ``mibe``), an ablation network
(``naming.ABLATIONS``), or a seed copy ``<name>_seed<k>``.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

from mibe_lab import settings
from mibe_lab.config import ExperimentConfig
from mibe_lab.naming import ABLATIONS, SEEDS, checkpoint_path, method_of, run_name, shipped_base
from mibe_lab.train.methods import LEARNED_METHODS, run_config
from mibe_lab.train.run_folder import resumed_config
from mibe_lab.train.ship import ship_run

DONE = "shipped.txt"
"""Marker written into a run folder once its checkpoint is shipped."""
PROTOCOL_EPISODES = 10_000
"""Training episodes of every run of the plan (the CrowdNav family's number)."""


@dataclass(frozen=True)
class RunSpec:
    """One training run of a plan."""

    scene: str
    name: str
    """Shipped name: a method, an ablation network or ``<name>_seed<k>``."""
    episodes: int = PROTOCOL_EPISODES
    """Training episodes (the budget is experience, not wall time)."""
    seed: int = 0
    overrides: tuple[str, ...] = ()
    """``section.field=value`` config overrides (``mibe-lab train --set``), e.g. a recipe variant."""
    learner: str = ""
    """The method, where ``name`` does not say it (a recipe variant's run); "" = from ``name``."""

    def __post_init__(self) -> None:
        if not isinstance(self.episodes, int) or self.episodes < 1:
            raise ValueError(f"episodes={self.episodes!r}; must be an int >= 1")

    @property
    def method(self) -> str:
        """The learned method this run trains."""
        return self.learner or method_of(self.name)

    def train_args(self, runs: Path, resume: bool = False) -> list[str]:
        """Arguments of ``mibe-lab train`` for this run.

        ``resume=True`` adds ``--resume`` and leaves the ``--set`` overrides out: a resumed run keeps
        the config stored in its ``last.pt``.
        """
        args = [
            "train",
            "--method",
            self.method,
            "--scenario",
            self.scene,
            "--seed",
            str(self.seed),
            "--out",
            str(self.folder(runs)),
            "--episodes",
            str(self.episodes),
            "--no-progress",
        ]
        base = shipped_base(self.name)
        if base in ABLATIONS:
            multi_interaction, kind = ABLATIONS[base]
            if not multi_interaction:
                args.append("--no-multi-interaction")
            args += ["--reward-kind", kind]
        if resume:
            args.append("--resume")
        elif self.overrides:
            args += ["--set", *self.overrides]
        return args

    def config(self) -> ExperimentConfig:
        """The config this run trains with (what ``train_args`` makes ``mibe-lab train`` build)."""
        multi_interaction, kind = ABLATIONS.get(shipped_base(self.name), (True, None))
        return run_config(
            self.method,
            self.scene,
            self.seed,
            multi_interaction=multi_interaction,
            reward_kind=kind,
            budget={"episodes": self.episodes},
            set_items=self.overrides,
        )

    def folder(self, runs: Path) -> Path:
        """The run folder."""
        return runs / f"{self.scene}_{self.name}_s{self.seed}"


PLAN: tuple[RunSpec, ...] = tuple(
    RunSpec(scene, run_name(name, seed), PROTOCOL_EPISODES, seed)
    for seed in SEEDS
    for scene in ("general_dense", "dense")
    for name in (*LEARNED_METHODS, *(a for a in ABLATIONS if a != "mibe"))
)
"""The equal-experience campaign: 6 methods and 3 ablation networks x 2 scenes x 3 seeds = 54 runs
of ``PROTOCOL_EPISODES`` episodes each, seed 0 of everything first."""


CONFIG_SECTIONS = ("method", "seed", "env", "reward", "net", "plan", "train")
"""The keys of a run's ``config.json`` or shipped JSON that make its ``ExperimentConfig``."""
PLAN_KEY = "plan_entry"
"""Key of the plan stamp in a shipped checkpoint's JSON (beside the config's sections, one of which,
``plan``, is the tree search's)."""


def plan_stamp(spec: RunSpec) -> dict:
    """What a shipped checkpoint records of the plan entry that trained it."""
    return {"episodes": spec.episodes, "seed": spec.seed, "overrides": list(spec.overrides)}


def ship_checkpoint(spec: RunSpec, folder: Path, data_dir: Path | None) -> Path:
    """Ship ``folder`` into ``data_dir`` (default ``settings.DATA_DIR``), stamped with its plan entry."""
    target = ship_run(folder, spec.scene, spec.name, data_dir=data_dir or settings.DATA_DIR)
    meta = target.with_suffix(".json")
    stamped = {**json.loads(meta.read_text()), PLAN_KEY: plan_stamp(spec)}
    tmp = meta.with_name(meta.name + ".tmp")
    tmp.write_text(json.dumps(stamped, indent=2))
    tmp.replace(meta)
    return target


def shipped_checkpoint(spec: RunSpec, data_dir: Path | None) -> Path | None:
    """The checkpoint this plan entry shipped into ``data_dir`` (default ``settings.DATA_DIR``), if any.

    Run folders are local; ``data/`` is what a checkout keeps, so a new checkout skips what an
    earlier one shipped, as long as the shipped config is the one the entry trains with today
    (``RunSpec.config``). Checkpoints shipped before the plan (no ``PLAN_KEY`` stamp matching the
    entry) do not count.
    """
    import json

    path = checkpoint_path(spec.scene, spec.name, data_dir)
    meta = path.with_suffix(".json")
    if not (path.exists() and meta.exists()):
        return None
    shipped = json.loads(meta.read_text())
    if shipped.get(PLAN_KEY) != plan_stamp(spec):
        return None
    # trained with the recipe the entry means today: a changed package default retrains it
    sections = {k: shipped[k] for k in CONFIG_SECTIONS if k in shipped}
    try:
        same = ExperimentConfig.from_dict(sections) == spec.config()
    except (TypeError, ValueError):  # a config this version cannot read is not today's recipe
        same = False
    return path if same else None


def already_shipped(
    spec: RunSpec,
    runs: Path,
    data_dir: Path | None,
    find_shipped: Callable[[RunSpec, Path | None], Path | None] = shipped_checkpoint,
) -> Path | None:
    """Where ``spec`` was shipped: its run folder's marker, else ``find_shipped`` (in ``data/``).

    A marker counts only while the run folder's config is the one the entry trains with today.

    Raises:
        ValueError: the folder holds a run of another recipe (a package default changed since it
            ran), naming the differing fields. The folder is the user's: move it aside to retrain.
    """
    folder = spec.folder(runs)
    marker = folder / DONE
    if marker.exists():
        _check_recipe(spec, folder)
        return Path(marker.read_text().strip())
    return find_shipped(spec, data_dir)


def _check_recipe(spec: RunSpec, folder: Path) -> None:
    """Raise ``ValueError`` if the run in ``folder`` was trained with another config than ``spec``'s."""
    stored_path = folder / "config.json"
    if not stored_path.exists():
        return
    saved = json.loads(stored_path.read_text())
    stored = ExperimentConfig.from_dict({k: saved[k] for k in CONFIG_SECTIONS if k in saved})
    try:
        resumed_config(stored, spec.config())
    except ValueError as error:
        raise ValueError(
            f"{folder} holds a run of another recipe than the plan trains today "
            f"({error}); move the folder aside to retrain it"
        ) from None


def train_run(spec: RunSpec, runs: Path, log=print, preexec_fn: Callable[[], object] | None = None) -> float:
    """Train ``spec`` into its run folder, resuming from its ``last.pt`` if it has one.

    Runs ``mibe-lab train`` in a subprocess (output appended to ``train.out``, after a line naming
    the command; ``preexec_fn`` runs in it before it starts). Returns the wall time in s.

    Raises:
        RuntimeError: the training exited with an error.
    """
    folder = spec.folder(runs)
    args = spec.train_args(runs, resume=(folder / "last.pt").exists())
    folder.mkdir(parents=True, exist_ok=True)
    log(f"start {folder.name}: mibe-lab {' '.join(args)}")
    start = time.perf_counter()
    with (folder / "train.out").open("a") as out:
        out.write(f"$ mibe-lab {' '.join(args)}\n")
        out.flush()
        code = subprocess.call(
            [sys.executable, "-m", "mibe_lab.cli", *args],
            stdout=out,
            stderr=subprocess.STDOUT,
            preexec_fn=preexec_fn,
        )
    if code != 0:
        raise RuntimeError(f"training {folder.name} failed (exit {code}); see {folder / 'train.out'}")
    return time.perf_counter() - start


def ship(
    spec: RunSpec,
    runs: Path,
    data_dir: Path | None = None,
    finish: Callable[[RunSpec, Path, Path | None], Path] = ship_checkpoint,
) -> Path:
    """``finish`` a trained run (default: ship it into ``data_dir``), then mark it ``DONE``."""
    folder = spec.folder(runs)
    target = finish(spec, folder, data_dir)
    (folder / DONE).write_text(f"{target}\n")
    return target


def run_one(
    spec: RunSpec,
    runs: Path,
    log=print,
    data_dir: Path | None = None,
    finish: Callable[[RunSpec, Path, Path | None], Path] = ship_checkpoint,
    find_shipped: Callable[[RunSpec, Path | None], Path | None] = shipped_checkpoint,
) -> Path:
    """Train (or resume) ``spec``, then ``finish`` it (default: ship it into ``data_dir``).

    ``finish(spec, folder, data_dir)`` returns the path recorded in the run's ``DONE`` marker;
    ``find_shipped(spec, data_dir)`` finds what an earlier checkout shipped (then nothing runs).
    """
    folder = spec.folder(runs)
    done = already_shipped(spec, runs, data_dir, find_shipped)
    if done is not None:
        log(f"skip {folder.name}: already shipped")
        return done
    wall_s = train_run(spec, runs, log)
    target = ship(spec, runs, data_dir, finish)
    log(f"done {folder.name} in {wall_s / 60:.1f} min -> {target}")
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


Finish = Callable[[RunSpec, Path, Path | None], Path]
"""``finish(spec, run_folder, data_dir)``: what happens to a trained run (default: ship it)."""
FindShipped = Callable[[RunSpec, Path | None], Path | None]
"""``find_shipped(spec, data_dir)``: where an earlier checkout shipped a run, or None."""


class Backend(Protocol):
    """Where a plan's runs go: ``backend(todo, runs, jobs, data_dir, finish, find_shipped)``.

    It trains (or resumes) every run of ``todo`` not yet shipped, ``finish``-es each, and returns
    the shipped paths in ``todo``'s order. ``local_pool`` is this machine; ``mibe_lab.train.cluster.
    ray_backend`` makes one for a Ray cluster.
    """

    def __call__(
        self,
        todo: list[RunSpec],
        runs: Path,
        jobs: int,
        data_dir: Path | None,
        finish: Finish,
        find_shipped: FindShipped,
    ) -> list[Path]:
        """Train and finish ``todo``; the shipped paths in its order."""


def local_pool(
    todo: list[RunSpec],
    runs: Path,
    jobs: int,
    data_dir: Path | None,
    finish: Finish,
    find_shipped: FindShipped,
) -> list[Path]:
    """The default backend: ``jobs`` subprocesses side by side on this machine.

    Raises:
        RuntimeError: some runs failed (the others are shipped); a rerun resumes them.
    """
    failures: list[str] = []

    def one(spec: RunSpec) -> Path | None:
        try:
            return run_one(
                spec,
                runs,
                log=lambda m: print(m + "\n", end="", flush=True),  # one write: runs log from threads
                data_dir=data_dir,
                finish=finish,
                find_shipped=find_shipped,
            )
        except (RuntimeError, ValueError) as error:  # one failed run must not stop the others
            print(f"failed {spec.folder(runs).name}: {error}", flush=True)
            failures.append(spec.folder(runs).name)
            return None

    with ThreadPoolExecutor(max_workers=jobs) as pool:
        done = list(pool.map(one, todo))
    if failures:
        raise RuntimeError(f"{len(failures)} run(s) failed: {failures}; rerun to resume them")
    return [p for p in done if p is not None]


def retrain(
    runs: Path = Path("runs/retrain"),
    jobs: int = 2,
    plan: tuple[RunSpec, ...] = PLAN,
    only: list[str] | None = None,
    data_dir: Path | None = None,
    finish: Finish = ship_checkpoint,
    find_shipped: FindShipped = shipped_checkpoint,
    backend: Backend = local_pool,
) -> list[Path]:
    """Run ``plan`` (or the named runs of it, in that order), ``jobs`` at a time, on ``backend``."""
    if jobs < 1:
        raise ValueError(f"jobs={jobs!r}; must be >= 1")
    todo = select(plan, runs, only)
    return backend(todo, runs, jobs, data_dir, finish, find_shipped)
