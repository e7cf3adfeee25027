"""What the notebooks need around their figures: small inline PNGs and clean stored files.

``compact_figures()`` (called once in every notebook's first cell) makes each inline matplotlib
figure a PNG at ``dpi`` with an adaptive 256-colour palette: line art and text look the same, and
a notebook's stored outputs shrink several times (the notebooks stay under 2 MB,
``tests/test_notebook_sources.py``).

``python -m mibe_lab.viz.notebook strip notebooks/*.ipynb`` removes what changes on every run
without meaning anything (cell execution timings, and the widget state an executed notebook
stores); ``make notebooks-sync`` runs it after
``jupytext --sync``. A file is rewritten only when something was removed. ``lesson_minutes``
estimates the time a lesson takes a student (its header states it; ``tests/test_notebook_sources.py``
keeps the two equal).
"""

from __future__ import annotations

import argparse
import base64
import io
import json
import math
from collections.abc import Iterable
from pathlib import Path
from typing import Any

RUN_METADATA = ("execution", "ExecuteTime", "collapsed_timing")
"""Cell metadata keys that only record when and how long a cell ran."""
RUN_NOTEBOOK_METADATA = ("widgets",)
"""Notebook metadata keys written by a run: ``nbconvert --execute`` stores every widget's state
under fresh ids each run (tens of kB per notebook); a live kernel rebuilds the widgets anyway."""
COMPACT_DPI = 80
"""Inline figures' resolution: 80 px per inch keeps 8-pt labels legible."""


def png_bytes(fig: Any, dpi: float = COMPACT_DPI, colors: int = 256) -> bytes:
    """``fig`` as a palette PNG at ``dpi``, cropped to what is drawn (as the inline backend does)."""
    from PIL import Image

    buffer = io.BytesIO()
    fig.canvas.print_figure(buffer, format="png", dpi=dpi, bbox_inches="tight", facecolor=fig.get_facecolor())
    image = Image.open(io.BytesIO(buffer.getvalue())).convert("RGB")
    out = io.BytesIO()
    image.quantize(colors, method=Image.Quantize.MEDIANCUT).save(out, format="png", optimize=True)
    return out.getvalue()


def compact_figures(dpi: float = COMPACT_DPI, colors: int = 256) -> None:
    """Show every matplotlib figure of this IPython session as a small palette PNG (see module doc).

    Call it after ``%matplotlib inline``. Outside IPython it does nothing.
    """
    from IPython import get_ipython
    from matplotlib.figure import Figure

    shell = get_ipython()
    if shell is None:
        return
    formatter = shell.display_formatter.formatters["image/png"]
    formatter.for_type(Figure, lambda fig: base64.b64encode(png_bytes(fig, dpi, colors)).decode("ascii"))


READING_WPM = 120
"""Words a minute a student reads the lessons' prose at (technical text with equations)."""
CODE_LINES_PER_MINUTE = 15
"""Code lines a minute a student reads and runs, outputs included."""
EXERCISE_MINUTES = 10
"""Minutes for a lesson's exercise."""


def lesson_minutes(notebook: dict[str, Any]) -> int:
    """A lesson's time, rounded up to 5 minutes: what its header and the README say.

    Its prose at ``READING_WPM``, its code at ``CODE_LINES_PER_MINUTE`` and its exercise
    (``EXERCISE_MINUTES``).
    """
    cells = notebook["cells"]
    words = sum(len("".join(c["source"]).split()) for c in cells if c["cell_type"] == "markdown")
    code = sum(len("".join(c["source"]).splitlines()) for c in cells if c["cell_type"] == "code")
    minutes = words / READING_WPM + code / CODE_LINES_PER_MINUTE + EXERCISE_MINUTES
    return int(5 * math.ceil(minutes / 5))


def strip_run_metadata(notebook: dict[str, Any]) -> bool:
    """Remove run metadata from a notebook (its JSON dict); True if any was there.

    ``RUN_METADATA`` goes from every cell, ``RUN_NOTEBOOK_METADATA`` from the notebook's own.
    """
    changed = False
    for key in RUN_NOTEBOOK_METADATA:
        if key in notebook.get("metadata", {}):
            del notebook["metadata"][key]
            changed = True
    for cell in notebook.get("cells", []):
        for key in RUN_METADATA:
            if key in cell.get("metadata", {}):
                del cell["metadata"][key]
                changed = True
    return changed


def strip_files(paths: Iterable[str | Path]) -> list[Path]:
    """``strip_run_metadata`` on each ``.ipynb`` file, rewritten (nbformat's layout) only if changed."""
    import nbformat

    changed = []
    for path in map(Path, paths):
        notebook = json.loads(path.read_text(encoding="utf-8"))
        if strip_run_metadata(notebook):
            nbformat.write(nbformat.from_dict(notebook), str(path))
            changed.append(path)
    return changed


def main(argv: list[str] | None = None) -> None:
    """``python -m mibe_lab.viz.notebook strip FILE...``."""
    parser = argparse.ArgumentParser(prog="python -m mibe_lab.viz.notebook", description=__doc__)
    parser.add_argument("command", choices=["strip"])
    parser.add_argument("paths", nargs="+")
    args = parser.parse_args(argv)
    for path in strip_files(args.paths):
        print(f"stripped run metadata from {path}")


if __name__ == "__main__":
    main()
