"""The names every config field chooses from: scenes, methods, reward kinds and switches, crowd seeds."""

from __future__ import annotations

SCENARIOS = ("general_dense", "dense", "crowdnav_classic")
"""Every simulated scene preset (``PRESETS``), by name."""
REAL_SCENES = ("eth", "hotel", "univ", "zara1", "zara2")
"""Recorded crowds (ETH and UCY, ``mibe_lab.sim.recordings``): the standard leave-one-out five."""
HUMAN_MODES = ("replay", "orca")
"""How the humans of a real-crowd scene move: as recorded (non-reactive), or as ORCA agents seeded
from the recording; simulated scenes are always ``orca``."""
VALUE_METHODS = ("cadrl", "lstm_rl", "sarl")
"""Learned methods that learn V(s) and act by one-step lookahead (CrowdNav)."""
Q_METHODS = ("rgl", "sg_dqn", "mibe")
"""Learned methods that learn Q(s, a) and act by tree search (eq. 25)."""
LEARNED_METHODS = VALUE_METHODS + Q_METHODS
METHODS = ("orca", *LEARNED_METHODS)
"""Every method the package compares, in table order: ORCA and the learned ones."""
REWARD_KINDS = ("mibe", "mibe_position", "crowdnav", "sg_dqn")
KINEMATICS = ("holonomic", "unicycle")
APF_DISTANCES = ("surface", "centre")
COLLISION_TERMS = ("tau_only", "literal")
ATTRACTIONS = ("linear", "unit")
DIRECTION_FORMS = ("heading", "progress")
MEMORIES = ("window", "episode")
LOSSES = ("mse", "huber")
CHECKPOINT_SELECT = ("success_then_time", "success")

PHASE_SEEDS = {"train": 0, "val": 1_000_000, "test": 2_000_000}
"""First crowd seed of each phase: training, validation and test crowds never overlap."""
SEED_STRIDE = 100_000
"""Crowd seeds per root seed within a phase: root seed ``S`` uses ``PHASE_SEEDS[p] + S * SEED_STRIDE + i``."""
NUM_ROOT_SEEDS = PHASE_SEEDS["val"] // SEED_STRIDE
"""Root seeds 0..9: a larger one would reach the next phase's crowds."""


def require(condition: bool, message: str) -> None:
    """Raise ``ValueError(message)`` unless ``condition``."""
    if not condition:
        raise ValueError(message)
