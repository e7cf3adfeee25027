"""Published numbers we compare with (never tune on): the paper's claims and the SARL paper's table.

Sources: the MIBE-DRL paper's text (its Tables 1-4 are images; the numbers it states in words are
here) and ``docs/reference_facts.md`` for the SARL paper (arXiv 1809.08835, Table I: invisible
robot, 5 circle-crossing humans who stop at their goals, 500 test episodes).
"""

from __future__ import annotations

MIBE_GENERAL_DENSE = {"safe_rate": 0.971, "nav_time_std": 1.603}
"""MIBE-DRL on the general dense scene (paper, Table 1 discussion)."""
FASTER_THAN_BEST_BASELINE_S = 0.235
"""MIBE-DRL's navigation time is "reduced by at least 0.235 s" against every compared method."""
CASE_TIMES_S = {"general_dense": 9.5, "dense": 10.2}
"""Navigation times of the qualitative cases (Figs 7-8): 5 and 10 humans."""
ABLATION_TIME_GAINS_S = {
    "general_dense": {"+Network": 0.693},
    "dense": {"+Network": 0.875, "+Reward": 0.194, "+Action": 0.788},
}
"""Navigation-time reductions of the paper's cumulative ablation rows (Tables 3-4 discussion)."""
SARL_TABLE_CROWDNAV = {
    "orca": {"success_rate": 0.43, "collision_rate": 0.57, "nav_time": 10.86},
    "cadrl": {"success_rate": 0.78, "collision_rate": 0.22, "nav_time": 10.80},
    "lstm_rl": {"success_rate": 0.95, "collision_rate": 0.03, "nav_time": 11.82},
    "sarl": {"success_rate": 1.00, "collision_rate": 0.00, "nav_time": 10.55},
}
"""SARL paper, Table I (invisible robot): the methods we can run on ``crowdnav_classic``."""
