"""The explorers of notebooks 02-06 under their old module name (kept for existing imports).

Each topic has its own module now: ``apf_plot`` (02), ``reward_plot`` (03), ``grid_plot`` (04) and
``attention_plot`` (06), all built on ``viz.explorer`` (``slider_explorer``, ``controls_row``,
``draw_scene``).
"""

from mibe_lab.viz.apf_plot import apf_explorer, apf_view, force_field, heading_rewards
from mibe_lab.viz.attention_plot import attention_explorer, attention_view, plot_attention
from mibe_lab.viz.explorer import CONTROL_WIDTH, controls_row, draw_scene, slider, slider_explorer
from mibe_lab.viz.grid_plot import angular_grid_explorer, angular_grid_view
from mibe_lab.viz.reward_plot import REWARD_KINDS_SHOWN, episode_reward_terms, reward_explorer, reward_view

__all__ = [
    "CONTROL_WIDTH",
    "REWARD_KINDS_SHOWN",
    "angular_grid_explorer",
    "angular_grid_view",
    "apf_explorer",
    "apf_view",
    "attention_explorer",
    "attention_view",
    "controls_row",
    "draw_scene",
    "episode_reward_terms",
    "force_field",
    "heading_rewards",
    "plot_attention",
    "reward_explorer",
    "reward_view",
    "slider",
    "slider_explorer",
]
