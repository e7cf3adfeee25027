"""The notebooks' explorers as a student meets them: JupyterLab in headless Chromium, fast mode.

For every notebook with an explorer (a code cell calling one of the ``*_explorer`` functions of
``mibe_lab/viz``): open it and check that the tab is not marked modified; check that the explorer
cell shows its text line before it has run and that the text above says so; Run All; then check
that no output holds a traceback or stderr and the console logged no error, that no label is cut,
no slider track squeezed and no figure scaled below its natural width; then move every slider with
the keyboard and with a mouse drag and toggle every check box with the mouse and the keyboard,
and check that each change redrew the figure exactly once (sliders recompute on release) and
changed it. ``test_the_checks_find_what_they_look_for`` runs the same checks on a notebook made to
fail each of them. Screenshots and per-step timings go to ``out/browser/``.
"""

from __future__ import annotations

import json
import re
import time
from pathlib import Path

import nbformat
import pytest
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

REPO = Path(__file__).resolve().parents[2]
EXPLORER_FUNCTIONS = sorted(
    {
        name
        for module in sorted((REPO / "mibe_lab" / "viz").glob("*.py"))
        for name in re.findall(r"^def (\w+_explorer)\(", module.read_text(), re.M)
    }
)
"""Every explorer the library offers: ``def *_explorer(`` in ``mibe_lab/viz/*.py``."""
CALL = re.compile(r"\b(" + "|".join(EXPLORER_FUNCTIONS) + r")\(")
UNRUN_NOTE = "until the cell has run"
"""What the text above every explorer says of the line the cell shows before it has run."""


def explorer_cells(source_cells: list[dict]) -> list[int]:
    """Indices of the code cells that call an explorer function (``{"type", "source"}`` cells)."""
    return [
        i
        for i, cell in enumerate(source_cells)
        if cell["type"] == "code"
        and CALL.search(
            "\n".join(line for line in cell["source"].splitlines() if not line.lstrip().startswith("#"))
        )
    ]


def _stored_cells(path: Path) -> list[dict]:
    return [{"type": c.cell_type, "source": c.source} for c in nbformat.read(path, as_version=4).cells]


EXPLORER_NOTEBOOKS = [
    path.name for path in sorted((REPO / "notebooks").glob("*.ipynb")) if explorer_cells(_stored_cells(path))
]


def test_every_explorer_and_its_notebook_is_found():
    """The two lists above come from a search: check it finds what is known to be there."""
    assert {
        "orca_explorer",
        "apf_explorer",
        "reward_explorer",
        "angular_grid_explorer",
        "attention_explorer",
        "planning_explorer",
        "ablation_explorer",
        "slider_explorer",
    } <= set(EXPLORER_FUNCTIONS)
    assert {
        "01_crowd_simulation_orca.ipynb",
        "04_angular_pedestrian_grid.ipynb",
        "08_tree_search_planning.ipynb",
        "12_ablation.ipynb",
        "13_safety_shield.ipynb",
    } <= set(EXPLORER_NOTEBOOKS)


# --- moving the controls ------------------------------------------------------------------------


def _slider_value(slider) -> tuple[float, float, float]:
    handle = slider.locator(".noUi-handle")
    return tuple(float(handle.get_attribute(f"aria-value{k}")) for k in ("now", "min", "max"))


def slider_key(page, slider) -> None:
    """One arrow-key press on the focused handle (right, or left at the maximum)."""
    now, _, high = _slider_value(slider)
    slider.locator(".noUi-handle").focus()
    page.keyboard.press("ArrowLeft" if now >= high else "ArrowRight")


def slider_drag(page, slider) -> None:
    """A mouse drag of the handle over a good part of the track, in steps, as a hand would."""
    now, low, high = _slider_value(slider)
    handle = slider.locator(".noUi-handle")
    handle.scroll_into_view_if_needed()
    box, track = handle.bounding_box(), slider.locator(".noUi-target").bounding_box()
    x0, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    fraction = (now - low) / (high - low) if high > low else 0.0
    x1 = track["x"] + track["width"] * (0.15 if fraction > 0.5 else 0.85)
    page.mouse.move(x0, y)
    page.mouse.down()
    for k in range(1, 9):
        page.mouse.move(x0 + (x1 - x0) * k / 8, y)
        page.wait_for_timeout(120)
    page.mouse.up()


def box_click(page, box) -> None:
    """A mouse click on the check box."""
    box.locator("input").click()


def box_key(page, box) -> None:
    """Space on the focused check box."""
    box.locator("input").focus()
    page.keyboard.press("Space")


def move_controls(nb, explorer) -> tuple[list, list[str]]:
    """Every slider by keyboard then mouse, every check box by mouse then keyboard.

    Returns:
        The ``Redraw`` of every change, and what went wrong: a change that did not change the
        control's value, that redrew other than once, or left the figure as it was.
    """
    page, changes, wrong = nb.page, [], []
    sliders = explorer.locator(".widget-slider")
    boxes = explorer.locator(".widget-checkbox")
    plan = [
        (sliders.nth(i), how, act)
        for i in range(sliders.count())
        for how, act in (("keyboard", slider_key), ("mouse drag", slider_drag))
    ]
    plan += [
        (boxes.nth(i), how, act)
        for i in range(boxes.count())
        for how, act in (("mouse click", box_click), ("keyboard", box_key))
    ]
    for control, how, act in plan:
        is_box = "checkbox" in (control.get_attribute("class") or "")
        name = control.locator(".widget-label-basic") if is_box else control.locator(".widget-label")
        name = name.inner_text().strip()

        def value(control=control, is_box=is_box):
            return (
                control.locator("input").is_checked()
                if is_box
                else control.locator(".widget-readout").inner_text()
            )

        before = value()
        change = nb.change(explorer, name, how, lambda control=control, act=act: act(page, control))
        changes.append(change)
        after = value()
        what = f'"{name}" by {how} ({before} -> {after})'
        if after == before:
            wrong.append(f"{what}: the value did not change")
            continue
        if change.redraws != 1:
            wrong.append(
                f"{what}: {change.redraws} figures drawn for one change (a slider that "
                "recomputes while dragged, or no redraw)"
            )
        if not change.changed:
            wrong.append(f"{what}: the figure stayed the same")
        if name == "test case" and f"test case {after}" not in change.text:
            wrong.append(
                f"{what}: the text under the figure does not name the case shown: {change.text.strip()!r}"
            )
    return changes, wrong


# --- the checks ---------------------------------------------------------------------------------


def check_before_run(nb, cells: list[dict], explorers: list[int]) -> list[str]:
    """Each explorer cell shows its text line until it has run, and the text above says so."""
    wrong = []
    for index in explorers:
        shown = nb.cell(index).locator(".jp-OutputArea").text_content()
        if "VBox(children=" not in shown:
            wrong.append(f"cell {index}: before it has run the explorer shows {shown[:200]!r}")
        above = [c["source"] for c in cells[:index] if c["type"] == "markdown"][-1:]
        if not above or UNRUN_NOTE not in " ".join(above[0].split()):
            wrong.append(
                f"cell {index}: the markdown above the explorer does not say what it shows {UNRUN_NOTE!r}"
            )
    return wrong


def check_opened_clean(nb) -> list[str]:
    """Opening (the kernel started, its info received) leaves the notebook unmodified."""
    if not nb.dirty():
        return []
    return [f"the tab is marked modified as soon as it opens; metadata changed: {nb.metadata_changes()}"]


def check_after_run(nb, console: list[str]) -> list[str]:
    """Every code cell ran, in order; no traceback, stderr, console error or scaled figure."""
    counts = nb.execution_counts()
    wrong = [] if counts == list(range(1, len(counts) + 1)) else [f"execution counts after Run All: {counts}"]
    wrong += nb.problems() + nb.scaled_figures() + console
    return wrong


def shoot(locator, path: Path) -> None:
    """Screenshot of one element, the window made taller for the time where the element needs it."""
    page, size = locator.page, locator.page.viewport_size
    height = locator.bounding_box()["height"]
    if height > size["height"] - 200:
        page.set_viewport_size({"width": size["width"], "height": int(height) + 300})
    try:
        locator.scroll_into_view_if_needed()
        locator.screenshot(path=str(path))
    finally:
        page.set_viewport_size(size)


@pytest.mark.parametrize("name", EXPLORER_NOTEBOOKS)
def test_explorer_in_jupyterlab(name, notebook, console, shots):
    nb = notebook(name)
    stem = Path(name).stem
    nb.open()
    wrong = check_opened_clean(nb)
    cells = nb.cells()
    explorers = explorer_cells(cells)
    assert explorers, f"{name}: no explorer cell in the notebook JupyterLab opened"
    wrong += check_before_run(nb, cells, explorers)
    shoot(nb.cell(explorers[0]), shots / f"{stem}_0_before_run.png")

    nb.run_all()
    wrong += check_after_run(nb, console)
    results = {"open_s": nb.timings["open_s"], "run_all_s": nb.timings["run_all_s"], "changes": []}
    for k, index in enumerate(explorers):
        explorer = nb.cell(index).locator(".widget-vbox").first
        if explorer.count() == 0:
            wrong.append(f"cell {index}: no explorer after Run All")
            continue
        shoot(explorer, shots / f"{stem}_{k + 1}a_after_run_all.png")
        wrong += [f"cell {index}: {problem}" for problem in nb.layout_problems(explorer)]
        start = time.monotonic()
        changes, moved_wrong = move_controls(nb, explorer)
        wrong += [f"cell {index}: {problem}" for problem in moved_wrong]
        results["changes"] += [
            {
                "control": c.control,
                "how": c.how,
                "redraws": c.redraws,
                "seconds_to_redraw": round(c.seconds, 2),
            }
            for c in changes
        ]
        results["controls_s"] = results.get("controls_s", 0.0) + time.monotonic() - start
        shoot(explorer, shots / f"{stem}_{k + 1}b_after_moving_every_control.png")
    wrong += [f"after the changes: {problem}" for problem in nb.problems() + console]
    (shots / f"{stem}_timings.json").write_text(json.dumps(results, indent=1))
    assert not wrong, f"{name}:\n  " + "\n  ".join(wrong)


# --- the checks themselves ----------------------------------------------------------------------

BROKEN_EXPLORER = """%matplotlib inline
import sys, time
import ipywidgets as widgets
from IPython.display import Javascript, display
from matplotlib.figure import Figure

print("a warning on stderr", file=sys.stderr)
display(Javascript("console.error('an error in the console')"))
out = widgets.Output()
slider = widgets.IntSlider(0, 0, 10, description="a description far too long to show")
wide = widgets.IntSlider(0, 0, 10, description="wide", layout={"width": "150px"})


def draw(_=None):
    time.sleep(0.6)
    fig = Figure(figsize=(20, 2))
    fig.add_subplot().set_title(f"value {slider.value}")
    with out:
        out.clear_output(wait=True)
        display(fig)
        if wide.value:
            raise ValueError("a traceback in the widget output")


slider.observe(draw, "value")
wide.observe(draw, "value")
draw()
widgets.VBox([widgets.HBox([slider, wide]), out])"""


def test_the_checks_find_what_they_look_for(notebook, lab, console):
    """A notebook made to fail every check: each check must report it."""
    nb_file = new_notebook(
        cells=[
            new_markdown_cell("## Explore\nno word on what the cell shows"),
            new_code_cell(BROKEN_EXPLORER),
        ]
    )
    nb_file.metadata["kernelspec"] = {"display_name": "Python 3", "language": "python", "name": "python3"}
    nbformat.write(nb_file, lab.root / "zz_checks.ipynb")
    nb = notebook("zz_checks.ipynb")
    nb.open()
    assert check_opened_clean(nb), "a notebook whose kernelspec differs from the kernel's opened clean"
    cells = nb.cells()
    assert explorer_cells(cells) == []  # no library explorer in it: name the cell by hand
    missing_note = check_before_run(nb, cells, [1])
    assert any(UNRUN_NOTE in problem for problem in missing_note), missing_note
    nb.run_all()
    after = check_after_run(nb, console)
    assert any("a warning on stderr" in problem for problem in after), after
    assert any("an error in the console" in problem for problem in after), after
    assert any(re.match(r"cell 1: a figure \d+ px wide is shown", problem) for problem in after), after
    explorer = nb.cell(1).locator(".widget-vbox").first
    layout = nb.layout_problems(explorer)
    assert any('label "a description far too long to show" is cut' in p for p in layout), layout
    assert any('slider "wide" has a track' in p for p in layout), layout
    _, moved = move_controls(nb, explorer)
    assert any(
        '"a description far too long to show" by mouse drag' in p and "figures drawn" in p for p in moved
    ), moved  # the slider left at continuous_update=True
    assert any("a traceback in the widget output" in p for p in nb.problems()), nb.problems()
