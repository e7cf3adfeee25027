"""Where each run of a plan stands: shipped, partial, another recipe or pending (`--status`)."""

from __future__ import annotations

from pathlib import Path

from mibe_lab.train.plan import PLAN, FindShipped, RunSpec, already_shipped, shipped_checkpoint
from mibe_lab.train.run_folder import last_complete_row


def status(
    plan: tuple[RunSpec, ...] = PLAN,
    runs: Path = Path("runs/retrain"),
    data_dir: Path | None = None,
    find_shipped: FindShipped = shipped_checkpoint,
) -> list[dict[str, object]]:
    """Where each run of ``plan`` stands, one dict per run, in plan order.

    ``state`` is ``shipped`` (done for today's recipe), ``partial`` (a run folder with episodes
    logged: the next ``retrain`` resumes it), ``other recipe`` (a folder trained with another
    config, which ``retrain`` refuses to touch) or ``pending``; ``episodes`` is how many it has
    logged (the whole budget once shipped) and ``wall_min`` its logged wall time.
    """
    rows: list[dict[str, object]] = []
    for spec in plan:
        folder = spec.folder(runs)
        row: dict[str, object] = {"run": folder.name, "episodes": 0, "of": spec.episodes, "wall_min": None}
        try:
            shipped = already_shipped(spec, runs, data_dir, find_shipped)
        except ValueError:
            shipped, row["state"] = None, "other recipe"
        if shipped is not None:
            row.update(state="shipped", episodes=spec.episodes, checkpoint=str(shipped))
        episodes, wall_s = logged(folder / "train_log.csv")
        if shipped is None:
            row["episodes"] = episodes
        row["wall_min"] = None if wall_s is None else wall_s / 60
        row.setdefault("state", "partial" if row["episodes"] else "pending")
        rows.append(row)
    return rows


def logged(log: Path) -> tuple[int, float | None]:
    """Episodes and wall seconds of the last complete row of a training log (``(0, None)`` if none)."""
    row = last_complete_row(log)
    if row is None:
        return 0, None
    try:
        wall = row.get("wall_s")
        return int(float(row["episode"])), (None if wall is None else float(wall))
    except (KeyError, ValueError):
        return 0, None


def print_status(rows: list[dict[str, object]]) -> None:
    """``status`` as a table, with a count per state."""
    for row in rows:
        wall = "" if row["wall_min"] is None else f"{row['wall_min']:6.1f} min"
        print(f"{row['run']:45} {row['state']:12} {row['episodes']:>6}/{row['of']:<6} {wall}")
    counts = {
        state: sum(r["state"] == state for r in rows) for state in dict.fromkeys(r["state"] for r in rows)
    }
    print(", ".join(f"{n} {state}" for state, n in counts.items()) + f" of {len(rows)} runs")
