"""One name per concept: method and scene lists are defined once and every registry agrees."""

from mibe_lab import config
from mibe_lab.nets import NETWORKS
from mibe_lab.policies import METHODS
from mibe_lab.results import SCENES, TABLE_NAMES
from mibe_lab.train.methods import IMITATION, LEARNED_METHODS, REWARD_OF


def test_method_names_come_from_config():
    assert METHODS is config.METHODS and LEARNED_METHODS is config.LEARNED_METHODS
    assert METHODS == ("orca", "cadrl", "lstm_rl", "sarl", "rgl", "sg_dqn", "mibe")
    assert tuple(NETWORKS) == LEARNED_METHODS == tuple(REWARD_OF) == tuple(IMITATION)


def test_scene_names_come_from_config():
    assert SCENES is config.SCENARIOS and set(config.PRESETS) == set(SCENES) == set(TABLE_NAMES)
