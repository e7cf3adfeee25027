"""The one explorer of every notebook: a row of controls around a plain view function.

A *view* takes parameter values and returns ``(figure, numbers)``: the figure to show and a dict of
what it draws (tested against the library in ``tests/viz``). ``slider_explorer(view, controls)``
lays the controls out with ``controls_row`` (each label shown whole, each slider track
``CONTROL_WIDTH`` less its label and readout, sliders that recompute only when released), redraws
the view once per change and, with a ``caption``, prints a line of its numbers below the figure.
``tests/browser`` checks all of it in JupyterLab.

The topic modules build their explorers on it: ``orca_plot`` (notebook 01), ``apf_plot`` (02),
``reward_plot`` (03), ``grid_plot`` (04), ``attention_plot`` (06), ``planning_plot`` (08) and
``results_plot`` (12); notebook 13 calls it directly. ``draw_scene`` is the scene they share:
one episode's world state, ``robot`` ``(9,)`` and ``humans`` ``(N, 5)`` (``state`` layouts, m and
m/s). Figures are ``matplotlib.figure.Figure`` objects, not pyplot ones, so nothing is shown twice
in a notebook and nothing stays open in tests.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import ipywidgets as widgets
import numpy as np
from IPython.display import display
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from mibe_lab.viz.trajectories import GOAL_COLOR, ROBOT_COLOR, human_color


def draw_scene(ax: Axes, robot: np.ndarray, humans: np.ndarray, *, extent: float = 5.0) -> None:
    """Robot (black), humans (tab10, numbered from 1 as graph nodes) and the goal (star) on ``ax``."""
    for i, (px, py, _, _, radius) in enumerate(humans):
        ax.add_patch(Circle((px, py), radius, fc=(*human_color(i)[:3], 0.3), ec=human_color(i), zorder=3))
        ax.annotate(str(i + 1), (px, py), ha="center", va="center", fontsize=8, zorder=6)
    ax.add_patch(Circle(tuple(robot[:2]), robot[4], fc="0.25", ec=ROBOT_COLOR, zorder=4))
    ax.plot(*robot[5:7], ls="", marker="*", ms=14, color=GOAL_COLOR, mec="black", mew=0.6, zorder=4)
    ax.set(xlim=(-extent, extent), ylim=(-extent, extent), aspect="equal", xlabel="x (m)", ylabel="y (m)")


def moved_robot(robot: np.ndarray, x: float | None, y: float | None) -> np.ndarray:
    """A copy of ``robot`` at ``(x, y)``; None keeps that coordinate."""
    moved = np.array(robot, dtype=float)
    moved[:2] = moved[0] if x is None else x, moved[1] if y is None else y
    return moved


CONTROL_WIDTH = "330px"
"""Width of one slider in an explorer: the longest label (``"human (0-based)"``, 112 px in
JupyterLab's font) plus the readout leaves a track of at least 120 px."""


def controls_row(controls: list[widgets.Widget]) -> widgets.HBox:
    """The explorers' row of controls, wrapping onto more lines where the notebook is narrow.

    Sliders get ``CONTROL_WIDTH``, a label as wide as its text (``description_width: initial``;
    the default 80 px cuts ``"heading (deg)"`` to ``"heading (..."``) and ``continuous_update=False``
    (a redraw takes up to seconds; a drag would queue one per value passed); check boxes lose the
    indent that would make each as wide as a slider and squeeze the sliders' tracks. The widgets
    are changed in place.
    """
    for control in controls:
        if isinstance(control, widgets.Checkbox):
            control.indent = False
            control.layout.width = "auto"
            control.layout.margin = "2px 16px 2px 2px"  # apart from the next control's label
        elif isinstance(control, (widgets.FloatSlider, widgets.IntSlider)):
            control.continuous_update = False
            control.style.description_width = "initial"
            control.layout.width = CONTROL_WIDTH
    return widgets.HBox(list(controls), layout={"flex_flow": "row wrap"})


def slider(low: float, high: float, value: float, step: float, label: str) -> widgets.FloatSlider:
    """A float slider from ``low`` to ``high`` that recomputes only when released."""
    return widgets.FloatSlider(
        value=value, min=low, max=high, step=step, description=label, continuous_update=False
    )


def slider_explorer(
    view: Callable[..., tuple[Figure, dict]],
    controls: dict[str, widgets.Widget],
    *,
    caption: Callable[[dict], str] | None = None,
    **fixed: Any,
) -> widgets.VBox:
    """Controls in a row (``controls_row``) above an output that shows ``view(**fixed, **values)``.

    Args:
        view: ``(figure, numbers)`` for keyword arguments ``fixed`` and one per control.
        controls: the widgets by the name of the view's argument each one sets.
        caption: if given, ``caption(numbers)`` is printed below the figure.
        **fixed: the view's other arguments.

    Returns:
        The panel; ``panel.update()`` redraws it and returns the view's numbers (for tests and
        scripted use).
    """
    out = widgets.Output()

    def update(_: Any = None) -> dict:
        fig, numbers = view(**fixed, **{k: w.value for k, w in controls.items()})
        with out:
            out.clear_output(wait=True)
            display(fig)
            if caption is not None:
                print(caption(numbers))
        return numbers

    row = controls_row(list(controls.values()))
    for control in controls.values():
        control.observe(update, "value")
    update()
    panel = widgets.VBox([row, out])
    panel.update = update
    return panel
