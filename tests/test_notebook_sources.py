"""The notebooks as they are stored: each paired with its jupytext source, small, without run metadata.

Every ``notebooks/NN_topic.ipynb`` has a ``py:percent`` twin ``notebooks/NN_topic.py``
(``notebooks/jupytext.toml``). The ``.py`` is what a reviewer reads and edits; ``make
notebooks-sync`` carries an edit either way and strips run metadata.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import jupytext
import nbformat
import pytest

from mibe_lab.viz.notebook import RUN_METADATA, RUN_NOTEBOOK_METADATA, lesson_minutes, strip_run_metadata

NOTEBOOKS = Path(__file__).resolve().parents[1] / "notebooks"
IPYNB = sorted(NOTEBOOKS.glob("[0-9][0-9]_*.ipynb"))
MAX_TOTAL_BYTES = 2_000_000
FIX = "run `make notebooks-sync` (jupytext --sync) and commit both files"


def _cells(notebook) -> list[tuple[str, str]]:
    return [(cell.cell_type, cell.source.strip("\n")) for cell in notebook.cells]


def test_the_notebooks_are_found():
    assert len(IPYNB) >= 14
    assert (NOTEBOOKS / "jupytext.toml").read_text().count("ipynb,py:percent") == 1


@pytest.mark.parametrize("path", IPYNB, ids=lambda p: p.name)
def test_each_notebook_agrees_with_its_py_source(path):
    source = path.with_suffix(".py")
    assert source.exists(), f"{path.name} has no paired source {source.name}: {FIX}"
    stored = _cells(nbformat.read(path, as_version=4))
    text = _cells(jupytext.read(source, fmt="py:percent"))
    if stored == text:
        return
    if len(stored) != len(text):
        detail = f"{len(stored)} cells in the .ipynb, {len(text)} in the .py"
    else:
        k = next(i for i, (a, b) in enumerate(zip(stored, text, strict=True)) if a != b)
        kind = "type" if stored[k][0] != text[k][0] else "source"
        detail = f"cell {k} differs in its {kind}:\n.ipynb: {stored[k]!r:.300}\n.py:    {text[k]!r:.300}"
    pytest.fail(f"{path.name} and {source.name} disagree ({detail}); {FIX}")


def test_no_stray_py_files():
    """Every .py in notebooks/ is a notebook's source (nothing there is collected as a test)."""
    stray = [p.name for p in NOTEBOOKS.glob("*.py") if not p.with_suffix(".ipynb").exists()]
    assert not stray, f"notebooks/ holds .py files that pair with no notebook: {stray}"


@pytest.mark.parametrize("path", IPYNB, ids=lambda p: p.name)
def test_no_run_metadata(path):
    notebook = json.loads(path.read_text(encoding="utf-8"))
    assert not strip_run_metadata(notebook), (
        f"{path.name} stores run metadata ({', '.join(RUN_METADATA + RUN_NOTEBOOK_METADATA)}): {FIX}"
    )


def test_all_notebooks_together_are_small():
    sizes = {p.name: p.stat().st_size for p in IPYNB}
    total = sum(sizes.values())
    largest = ", ".join(f"{n} {s / 1e6:.2f} MB" for n, s in sorted(sizes.items(), key=lambda x: -x[1])[:3])
    assert total <= MAX_TOTAL_BYTES, (
        f"the notebooks weigh {total / 1e6:.2f} MB together (limit {MAX_TOTAL_BYTES / 1e6:.0f} MB; "
        f"largest: {largest}): show shipped figures by reference and keep `compact_figures()` "
        "in the first cell"
    )


def test_strip_run_metadata():
    notebook = {"cells": [{"metadata": {"execution": {"a": 1}, "tags": ["x"]}}, {"metadata": {}}]}
    assert strip_run_metadata(notebook)
    assert notebook["cells"][0]["metadata"] == {"tags": ["x"]}
    assert not strip_run_metadata(notebook)


def test_strip_run_metadata_drops_stored_widget_state():
    state = {"application/vnd.jupyter.widget-state+json": {"state": {}, "version_major": 2}}
    notebook = {"metadata": {"kernelspec": {"name": "python3"}, "widgets": state}, "cells": []}
    assert strip_run_metadata(notebook)
    assert notebook["metadata"] == {"kernelspec": {"name": "python3"}}
    assert not strip_run_metadata(notebook)


HEADER = re.compile(
    r"\*\*What you will learn:\*\* .+\*\*Needs:\*\* .+\*\*Time:\*\* about (\d+) minutes\.", re.S
)


@pytest.mark.parametrize("path", IPYNB, ids=lambda p: p.name)
def test_each_lesson_opens_with_what_it_teaches_needs_and_takes(path):
    notebook = json.loads(path.read_text())
    first = "".join(notebook["cells"][0]["source"])
    said = HEADER.search(first)
    assert said, f"{path.name}: the first cell lacks 'What you will learn / Needs / Time'"
    assert int(said.group(1)) == lesson_minutes(notebook) <= 45, path.name


def test_the_readme_states_the_course_s_total_time():
    lessons = [p for p in IPYNB if "_appendix_" not in p.name]
    total = sum(lesson_minutes(json.loads(p.read_text())) for p in lessons)
    appendix = sum(lesson_minutes(json.loads(p.read_text())) for p in IPYNB if p not in lessons)
    readme = (NOTEBOOKS.parent / "README.md").read_text()
    assert f"about {total / 60:.1f} hours" in readme and total <= 8 * 60
    assert f"the appendix {appendix} minutes more" in readme
