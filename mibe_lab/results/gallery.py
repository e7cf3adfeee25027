"""Which test crowds to show: the first one where each method fails, from the stored outcomes."""

from __future__ import annotations

from pathlib import Path

from mibe_lab.results.files import read_episodes


def first_failures(
    scene: str, rows: list[str], folder: str | Path | None = None
) -> dict[str, tuple[int, str]]:
    """``{row: (case, outcome)}``: each row's first test crowd it did not solve.

    A row that solved every one is left out. ``case`` is the crowd's index in the evaluation
    (``evaluate.run_case``).
    """
    episodes = read_episodes(scene, folder)
    out = {}
    for row in rows:
        for case, episode in enumerate(episodes.get(row, [])):
            if episode["outcome"] != "success":
                out[row] = (case, episode["outcome"])
                break
    return out
