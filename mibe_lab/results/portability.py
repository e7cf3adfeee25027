"""Does this machine reproduce the shipped results? The CPU fingerprint, near-ties, and the checks.

Floating-point results depend on the CPU in their last bits. Where those bits enter:

* **NumPy** picks its float64 ``arctan2``, ``exp``, ``log`` and ``power`` loops by the CPU at run time
  (AVX-512 runs SVML kernels). The simulator's one such call, the goal direction that turns a
  robot-frame action into a world velocity, now goes through ``sim.angles.atan2``, whose bits are
  the same on every CPU; ``sqrt``, ``+ - * /``, float64 ``sin`` and ``cos`` and numba's ORCA were
  already. So the simulator steps identically everywhere: a trajectory can only part from the
  shipped one where the policy chose another action.
* **torch** runs its elementwise kernels (``sin``, ``cos``, ``atan2``, ``exp``, reductions) in AVX-512
  or AVX2 variants (``ATEN_CPU_CAPABILITY``), which differ in the last bit on some arguments; on
  this package's networks the values are otherwise bit-identical. Such a difference changes an
  action only where the choice was nearly a tie: two values within rounding of each other at an
  ``argmax`` or at the cut of the tree search's top-w, or a heading feature on its wrap at +-pi
  (``tree_search.decision_margin``, ``state.heading_wrap_margin``). Each decision records how near
  it came (``Decision.margin``); ``NEAR_TIE`` is the line below which it may go either way.
* **numba** compiles for the host CPU, without fast-math: no operation is fused or reordered, so
  ``NUMBA_CPU_NAME`` changes no result.

So the shipped results are exact on a machine with their ``fingerprint`` (``platform.json`` beside
them), and elsewhere every episode either takes the shipped path step for step or leaves it at a
recorded near-tie: ``check_paths`` tests that on the first batch of every re-run row, against the
per-step path hashes stored with the results (``paths_<scene>.npz``), and ``compare_results``
counts what moves in a whole re-evaluation (``mibe-lab reproduce --check``).
"""

from __future__ import annotations

import json
import os
import platform
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mibe_lab.evaluate import EpisodeRecords
from mibe_lab.naming import is_seed_copy
from mibe_lab.results.files import SCENES, Job, read_episodes, results_dir
from mibe_lab.results.reproduce import BATCH, evaluate_job, plan_jobs, same_as

NEAR_TIE = 1e-5
"""A decision whose margin is below this (value units, or rad for a heading wrap) is a near-tie.
Measured on the first 25 validation crowds of every planned row, both scenes, torch's AVX-512
kernels against its AVX2 ones (``ATEN_CPU_CAPABILITY=avx2``): margins of the same decision differ by
at most 1.2e-7, one float32 step at 1; the line is 80 times that."""
FINGERPRINT_FILE = "platform.json"
"""The fingerprint of the machine that wrote a results folder."""
TIMING_COLUMNS = ("shield_ms_per_call",)
"""Table columns that are wall-clock timings of the evaluation itself, not results: never compared."""
EXACT_KEYS = ("machine", "torch", "torch_cpu_capability")
"""The parts of a fingerprint that decide the last bits (``fingerprint``)."""


CPU_VARIABLES = (
    "ATEN_CPU_CAPABILITY",
    "MKL_ENABLE_INSTRUCTIONS",
    "NUMBA_CPU_NAME",
    "NPY_DISABLE_CPU_FEATURES",
)
"""The variables that make torch, MKL, numba and NumPy act as on an older CPU (an AVX2 user's, say)."""


def fingerprint() -> dict[str, str]:
    """What decides this machine's last bits, and what else is worth knowing when they differ.

    ``torch_cpu_capability`` is the kernel set torch runs (``AVX512``, ``AVX2``, ``DEFAULT``, ...:
    the CPU's ISA, or ``ATEN_CPU_CAPABILITY``); the versions are the libraries'.
    """
    import numba
    import torch

    return {
        "machine": platform.machine(),
        "torch": torch.__version__,
        "torch_cpu_capability": torch.backends.cpu.get_cpu_capability(),
        "numpy": np.__version__,
        "numba": numba.__version__,
        "python": platform.python_version(),
    }


def stored_fingerprint(folder: Path | None = None) -> dict[str, str] | None:
    """The fingerprint stored with a results folder (None if it has none)."""
    path = Path(folder or results_dir()) / FINGERPRINT_FILE
    return json.loads(path.read_text()) if path.exists() else None


def same_bits(stored: dict[str, str] | None, here: dict[str, str] | None = None) -> bool:
    """True when this machine computes what the machine of ``stored`` did, to the last bit."""
    here = here or fingerprint()
    return stored is not None and all(stored.get(k) == here.get(k) for k in EXACT_KEYS)


def path_hashes(robot_path: np.ndarray) -> np.ndarray:
    """``(T + 1,)`` uint32 CRC-32 of each step's robot state ``(T + 1, 9)`` float64, bit for bit."""
    rows = np.ascontiguousarray(robot_path, dtype=np.float64)
    return np.array([zlib.crc32(row.tobytes()) for row in rows], dtype=np.uint32)


def first_batch_jobs(scene: str) -> list[Job]:
    """The rows whose first batch is re-run.

    Every seed-0 row, shielded ones included, and the first
    seed copy (the same evaluation code as the other copies, which differ in weights only), each
    equivalent pair once (``mibe (tree search)`` is ``mibe``).
    """
    jobs, copy_seen = [], False
    for job in plan_jobs(scene, shield=scene != "crowdnav_classic"):
        if same_as(job) is not None:
            continue
        if is_seed_copy(job.name):
            if copy_seen:
                continue
            copy_seen = True
        jobs.append(job)
    return jobs


def run_first_batch(job: Job) -> EpisodeRecords:
    """``job``'s first ``reproduce.BATCH`` test episodes, as ``reproduce`` runs them, paths kept."""
    return evaluate_job(job, BATCH, keep_paths=True)[1]


def write_paths(scene: str, folder: Path) -> Path:
    """Store the per-step path hashes of ``first_batch_jobs(scene)`` and this machine's fingerprint."""
    arrays = {}
    for job in first_batch_jobs(scene):
        rec = run_first_batch(job)
        for seed, path in zip(rec.seeds, rec.robot_path, strict=True):
            arrays[f"{job.label}|{int(seed)}"] = path_hashes(path)
    folder.mkdir(parents=True, exist_ok=True)
    out = folder / f"paths_{scene}.npz"
    np.savez_compressed(out, **arrays)
    (folder / FINGERPRINT_FILE).write_text(json.dumps(fingerprint(), indent=2) + "\n")
    return out


@dataclass(frozen=True)
class Parting:
    """An episode whose path here left the stored one."""

    label: str
    seed: int
    step: int
    """The decision after which the robot's state first differs (0 = the first decision)."""
    margin: float
    """That decision's margin here (``Decision.margin``)."""

    @property
    def near_tie(self) -> bool:
        """The parting is explained: the choice there was within ``NEAR_TIE`` of another."""
        return self.margin < NEAR_TIE


def check_paths(scene: str, folder: Path | None = None) -> tuple[int, list[Parting]]:
    """Re-run the first batches and compare each episode's path, step by step, with the stored one.

    Returns ``(episodes compared, partings)``. Every episode not among the partings took the stored
    path bit for bit, so its outcome, time and separation are the stored ones (checked too).

    Raises:
        FileNotFoundError: the folder has no ``paths_<scene>.npz`` (``write_paths``).
        AssertionError: a row stored with other episodes, or an unparted episode whose outcome
            differs from the stored row (the results are not of these checkpoints or this code).
    """
    folder = Path(folder or results_dir())
    path = folder / f"paths_{scene}.npz"
    if not path.exists():
        raise FileNotFoundError(
            f"no stored paths {path}; `mibe_lab.results.portability.write_paths` writes them"
        )
    stored = np.load(path)
    rows = read_episodes(scene, folder)
    compared, partings = 0, []
    for job in first_batch_jobs(scene):
        rec = run_first_batch(job)
        for i, seed in enumerate(rec.seeds):
            key = f"{job.label}|{int(seed)}"
            assert key in stored.files, f"{scene}: no stored path of {key}"
            here, there = path_hashes(rec.robot_path[i]), stored[key]
            compared += 1
            same = len(here) == len(there) and bool((here == there).all())
            if same:
                row = rows[job.label][i]
                assert (row["seed"], row["outcome"], f"{row['time']:.2f}") == (
                    int(seed),
                    str(rec.outcome[i]),
                    f"{rec.time[i]:.2f}",
                ), f"{scene} {job.label} crowd {seed}: same path, other stored outcome"
                continue
            common = min(len(here), len(there))
            differ = np.nonzero(here[:common] != there[:common])[0]
            step = int(differ[0]) if len(differ) else common  # the first state that differs
            margin = float(rec.margins[i][step - 1]) if step >= 1 else float("nan")
            partings.append(Parting(job.label, int(seed), step - 1, margin))
    return compared, partings


def compare_results(
    folder: Path, shipped: Path | None = None, scenes: tuple[str, ...] = SCENES
) -> dict[str, Any]:
    """What differs between a re-evaluation in ``folder`` and the shipped results, per scene.

    Returns ``{scene: {"rows", "evaluated", "outcomes", "times", "separations", "near_ties",
    "with_margin", "tied", "margins", "cells"}}``: rows compared and how many of them were
    evaluated (the others were read back from stored results, as ``reproduce`` does for unchanged
    extra seeds), rows whose outcome / time (0.01 s) / minimum separation (1e-6 m) differ, how
    many of the differing rows had a decision within ``NEAR_TIE`` in either run (of those with a
    recorded margin), how many of all rows with a recorded margin had one (``tied`` of
    ``margins``: the base rate), and the
    table cells that move (``file: row / column: shipped -> here``; timings left out).
    """
    shipped = Path(shipped or results_dir())
    report: dict[str, Any] = {}
    for scene in scenes:
        if not (folder / f"episodes_{scene}.csv").exists():
            continue
        mine, theirs = read_episodes(scene, folder), read_episodes(scene, shipped)
        keys = (
            "rows",
            "evaluated",
            "outcomes",
            "times",
            "separations",
            "near_ties",
            "with_margin",
            "tied",
            "margins",
        )
        counts = dict.fromkeys(keys, 0)
        for label, rows in mine.items():
            for a, b in zip(rows, theirs.get(label, []), strict=False):
                if a["seed"] != b["seed"]:
                    raise ValueError(
                        f"{scene} {label}: crowd {a['seed']} against {b['seed']}; other episodes"
                    )
                counts["rows"] += 1
                counts["evaluated"] += a.get("min_margin") is not None
                moved = False
                if a["outcome"] != b["outcome"]:
                    counts["outcomes"] += 1
                    moved = True
                if f"{a['time']:.2f}" != f"{b['time']:.2f}":
                    counts["times"] += 1
                    moved = True
                if f"{a['min_separation']:.6f}" != f"{b['min_separation']:.6f}":
                    counts["separations"] += 1
                    moved = True
                recorded = [m for m in (a.get("min_margin"), b.get("min_margin")) if m is not None]
                margin = min(recorded) if recorded else None  # either run's nearest tie
                if margin is not None and not np.isnan(margin):
                    counts["margins"] += 1
                    counts["tied"] += int(margin < NEAR_TIE)
                if moved and margin is not None and not np.isnan(margin):
                    counts["with_margin"] += 1
                    counts["near_ties"] += int(margin < NEAR_TIE)
        cells = []
        whole = all(len(rows) == len(theirs.get(label, [])) for label, rows in mine.items())
        for name in sorted(p.name for p in folder.glob("table*.md")) if whole else ():  # same episodes
            stem = name.removesuffix(".md")
            if not stem.endswith(f"_{scene}") or stem.endswith(f"_general_{scene}"):
                continue
            if not (shipped / name).exists():
                continue
            here, there = read_table_cells(folder / name), read_table_cells(shipped / name)
            for (row, column), value in here.items():
                old = there.get((row, column))
                if column in TIMING_COLUMNS:
                    continue
                if old is not None and old != value:
                    cells.append(f"{name}: {row} / {column}: {old} -> {value}")
        report[scene] = {**counts, "cells": cells}
    return report


def read_table_cells(path: Path) -> dict[tuple[str, str], str]:
    """``{(row, column): cell}`` of every Markdown table in ``path`` (the first cell names the row)."""
    cells: dict[tuple[str, str], str] = {}
    header: list[str] | None = None
    for line in Path(path).read_text().splitlines():
        if not line.startswith("|"):
            header = None
            continue
        parts = [c.strip() for c in line.strip().strip("|").split("|")]
        if header is None:
            header = parts
        elif not set("".join(parts)) <= set("-: "):
            cells.update({(parts[0], col): value for col, value in zip(header[1:], parts[1:], strict=False)})
    return cells


def format_report(report: dict[str, Any], here: dict[str, str], stored: dict[str, str] | None) -> str:
    """``compare_results`` as the lines ``mibe-lab reproduce --check`` prints."""
    exact = same_bits(stored, here)
    forced = [f"{k}={os.environ[k]}" for k in CPU_VARIABLES if os.environ.get(k)]
    lines = [
        f"this machine: {', '.join(f'{k} {here[k]}' for k in EXACT_KEYS)}"
        + (f" (set: {' '.join(forced)})" if forced else ""),
        f"shipped by:   {', '.join(f'{k} {stored.get(k)}' for k in EXACT_KEYS) if stored else 'unknown'}",
        "the same bits: every row should repeat exactly"
        if exact
        else "other bits: rows may move where a decision was a near-tie (mibe_lab.results.portability)",
    ]
    for scene, r in report.items():
        lines.append(
            f"{scene}: {r['rows']} rows ({r['evaluated']} evaluated here, the others read back from "
            f"the stored results); differ: {r['outcomes']} outcomes, {r['times']} times, "
            f"{r['separations']} minimum separations; {r['near_ties']} of the {r['with_margin']} "
            f"differing rows had a near-tie (margin < {NEAR_TIE:g}), as had "
            f"{r['tied'] / max(r['margins'], 1):.0%} of all rows"
        )
        lines += [f"  moves: {cell}" for cell in r["cells"]] or ["  no table cell moves"]
    return "\n".join(lines)
