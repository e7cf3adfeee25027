"""Self-checking notebook exercises: ``check_<name>(student_function)`` says what is wrong.

One module per notebook topic; every checker prints its verdict (the first failing case with a
hint, or that all passed) and returns True only when all pass, and reports a stub that still raises
``NotImplementedError`` as "not implemented yet". Worked answers: ``mibe_lab.exercises.solutions``.
"""

from mibe_lab.exercises.ablation import check_paired_gain
from mibe_lab.exercises.angular_grid import check_angular_grid
from mibe_lab.exercises.apf import check_repulsive_force
from mibe_lab.exercises.attention import check_attention_weights
from mibe_lab.exercises.baselines import check_lookahead_action
from mibe_lab.exercises.evaluation import check_episode_safety
from mibe_lab.exercises.learned import check_slow_share
from mibe_lab.exercises.network import check_dueling_q
from mibe_lab.exercises.orca import check_permitted
from mibe_lab.exercises.planning import check_eq25_blend
from mibe_lab.exercises.quickstart import check_wilson_interval
from mibe_lab.exercises.real_crowds import check_nearest_in_range
from mibe_lab.exercises.rewards import check_safety_reward
from mibe_lab.exercises.shield import check_shield_choice, check_swept_clearance
from mibe_lab.exercises.temporal import check_gru_cell
from mibe_lab.exercises.train_your_own import check_kept_episode
from mibe_lab.exercises.training import check_double_dqn_target

__all__ = [
    "check_angular_grid",
    "check_attention_weights",
    "check_double_dqn_target",
    "check_dueling_q",
    "check_episode_safety",
    "check_eq25_blend",
    "check_gru_cell",
    "check_kept_episode",
    "check_lookahead_action",
    "check_nearest_in_range",
    "check_paired_gain",
    "check_permitted",
    "check_repulsive_force",
    "check_safety_reward",
    "check_shield_choice",
    "check_slow_share",
    "check_swept_clearance",
    "check_wilson_interval",
]
