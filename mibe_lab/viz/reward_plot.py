"""The reward terms along recorded episodes (notebook 03, eq. 18-24), and their explorer.

Every number comes from ``mibe_lab.inductive_bias.rewards.episode_reward_terms``.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import ipywidgets as widgets
import numpy as np
from matplotlib.figure import Figure

from mibe_lab.config import RewardConfig
from mibe_lab.inductive_bias.rewards import episode_reward_terms
from mibe_lab.viz.explorer import slider, slider_explorer

REWARD_KINDS_SHOWN = ("mibe", "crowdnav", "sg_dqn")
"""Rewards compared in notebook 03: the paper's and its two baselines'."""


def reward_view(
    records: Any,
    *,
    episode: int = 0,
    zeta: float = 0.1,
    vartheta: float = 0.1,
    tau: float = -0.25,
    d_safe: float = 0.2,
    dt: float = 0.25,
) -> tuple[Figure, dict]:
    """The MIBE terms along one recorded episode, and the three rewards' totals on the same steps.

    Args:
        records: ``EpisodeRecords`` with paths (``run_episodes(..., record=True)``).
        episode: which episode.
        zeta: direction reward weight (eq. 17).
        vartheta: progress scale (eq. 18).
        tau: collision penalty (eq. 20).
        d_safe: safety distance, m (eq. 22; every kind uses it).
        dt: time step, s.

    Returns:
        The figure and ``{"terms": MIBE's {term: (T,)}, "returns": {kind: undiscounted sum}}``.
    """
    timed_out = records.outcome[episode] == "timeout"
    paths = records.robot_path[episode], records.human_path[episode]
    base = RewardConfig(zeta=zeta, vartheta=vartheta, tau=tau, d_safe=d_safe)
    by_kind = {
        kind: episode_reward_terms(dataclasses.replace(base, kind=kind), *paths, dt, timed_out=timed_out)
        for kind in REWARD_KINDS_SHOWN
    }
    t = dt * np.arange(1, len(paths[0]))
    fig = Figure(figsize=(10, 3.6), layout="constrained")
    ax, cmp = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    for term in ("direction", "goal", "collision", "safety"):
        ax.plot(t, by_kind["mibe"][term], lw=1.2, label=term)
    ax.plot(t, by_kind["mibe"]["total"], "k", lw=2, label="total (eq. 24)")
    ax.set(
        xlabel="time (s)",
        ylabel="reward per step",
        title=f"MIBE terms, episode {episode} ({records.outcome[episode]})",
    )
    for kind, terms in by_kind.items():
        cmp.plot(t, terms["total"], lw=1.5, label=kind)
    cmp.set(xlabel="time (s)", title="total reward of the three systems on the same steps")
    for a in (ax, cmp):
        a.axhline(0, color="0.6", lw=0.6)
        a.legend(fontsize=8)
    returns = {kind: float(terms["total"].sum()) for kind, terms in by_kind.items()}
    return fig, {"terms": by_kind["mibe"], "returns": returns}


def reward_explorer(records: Any, dt: float = 0.25) -> widgets.VBox:
    """Sliders over the episode and the MIBE constants for ``reward_view``."""
    controls = {
        "episode": widgets.IntSlider(
            0, 0, len(records.outcome) - 1, description="episode", continuous_update=False
        ),
        "zeta": slider(0.0, 0.5, 0.1, 0.01, "zeta"),
        "vartheta": slider(0.0, 1.0, 0.1, 0.05, "vartheta"),
        "tau": slider(-1.0, 0.0, -0.25, 0.05, "tau"),
        "d_safe": slider(0.05, 0.5, 0.2, 0.05, "d_safe (m)"),
    }
    return slider_explorer(reward_view, controls, records=records, dt=dt)


__all__ = ["REWARD_KINDS_SHOWN", "episode_reward_terms", "reward_explorer", "reward_view"]
