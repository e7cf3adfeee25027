"""Frozen, documented configuration dataclasses and the paper's scene presets, split by idea.

* ``registries``: the names every field chooses from (scenes, methods, reward kinds, crowd seeds);
* ``env``: the simulator's ``EnvConfig`` and the scene presets;
* ``experiment``: the reward, network, tree-search, training and shield configs and the
  ``ExperimentConfig`` that holds a run's;
* ``migration``: how a stored config of an earlier version reads today;
* ``overrides``: ``--set section.field=value``.

Every default is the paper's "Implementation details" value where the paper gives one, otherwise the
CrowdNav family's (``docs/reference_facts.md``) and marked as such. Configs round-trip through JSON so
that every run folder and checkpoint carries the exact settings that produced it. The full config a
run trains with (defaults, the method's recipe, fast mode, ``--set``) is
``mibe_lab.train.methods.run_config``; ``mibe-lab train --print-config`` prints it.
"""

from mibe_lab.config.env import (
    CROWDNAV_CLASSIC,
    DENSE,
    GENERAL_DENSE,
    PRESETS,
    REAL_PRESETS,
    TRANSFER_FROM,
    EnvConfig,
    scenario_config,
)
from mibe_lab.config.experiment import (
    LINKED,
    ExperimentConfig,
    NetConfig,
    PlanConfig,
    RewardConfig,
    TrainConfig,
    discount_per_step,
)
from mibe_lab.config.migration import LEGACY, RENAMED
from mibe_lab.config.overrides import apply_overrides
from mibe_lab.config.registries import (
    APF_DISTANCES,
    ATTRACTIONS,
    CHECKPOINT_SELECT,
    COLLISION_TERMS,
    DIRECTION_FORMS,
    HUMAN_MODES,
    KINEMATICS,
    LEARNED_METHODS,
    LOSSES,
    MEMORIES,
    METHODS,
    NUM_ROOT_SEEDS,
    PHASE_SEEDS,
    Q_METHODS,
    REAL_SCENES,
    REWARD_KINDS,
    SCENARIOS,
    SEED_STRIDE,
    VALUE_METHODS,
)
from mibe_lab.config.shield import (
    SHIELD_FALLBACKS,
    SHIELD_PREDICTIONS,
    SHIELD_SETTINGS,
    ShieldConfig,
    shield_config,
)

__all__ = [
    "APF_DISTANCES",
    "ATTRACTIONS",
    "CHECKPOINT_SELECT",
    "COLLISION_TERMS",
    "CROWDNAV_CLASSIC",
    "DENSE",
    "DIRECTION_FORMS",
    "GENERAL_DENSE",
    "HUMAN_MODES",
    "KINEMATICS",
    "LEARNED_METHODS",
    "LEGACY",
    "LINKED",
    "LOSSES",
    "MEMORIES",
    "METHODS",
    "NUM_ROOT_SEEDS",
    "PHASE_SEEDS",
    "PRESETS",
    "REAL_PRESETS",
    "REAL_SCENES",
    "Q_METHODS",
    "RENAMED",
    "REWARD_KINDS",
    "SCENARIOS",
    "SEED_STRIDE",
    "VALUE_METHODS",
    "EnvConfig",
    "ExperimentConfig",
    "NetConfig",
    "PlanConfig",
    "RewardConfig",
    "SHIELD_FALLBACKS",
    "SHIELD_PREDICTIONS",
    "SHIELD_SETTINGS",
    "TRANSFER_FROM",
    "ShieldConfig",
    "TrainConfig",
    "apply_overrides",
    "discount_per_step",
    "shield_config",
    "scenario_config",
]
