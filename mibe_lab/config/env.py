"""The simulator's config (``EnvConfig``) and the paper's scene presets."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from mibe_lab.config.registries import HUMAN_MODES, KINEMATICS, REAL_SCENES, SCENARIOS, require


@dataclass(frozen=True)
class EnvConfig:
    """The simulated scene (CrowdNav-compatible; ``mibe_lab.sim`` describes its semantics)."""

    scenario: str = "general_dense"
    """Scene name: one of ``SCENARIOS`` (simulated; naming and the human-placement rules) or of
    ``REAL_SCENES`` (recorded pedestrians; ``mibe_lab.sim.real_crowd``). In a real scene
    ``num_humans`` is how many pedestrians the robot sees: the nearest within ``sensing_range``."""
    num_circle_humans: int = 5
    """Humans starting on the circle and heading for the antipode (circle crossing)."""
    num_square_humans: int = 0
    """Humans with start and goal in opposite halves of the square (square crossing)."""
    humans_stop_at_goal: bool = False
    """CrowdNav's rule (True: humans stay at their goal) or the paper's (False: a new goal in the square)."""
    time_step: float = 0.25
    """Simulation step dt in s (CrowdNav)."""
    time_limit: float = 25.0
    """Episode length in s; the episode times out once the elapsed time reaches it."""
    robot_radius: float = 0.3
    """Robot radius r_0 in m (paper)."""
    human_radius: float = 0.3
    """Human radius r_i in m (paper)."""
    v_pref: float = 1.0
    """Preferred (= maximum) speed of robot and humans in m/s (paper)."""
    square_width: float = 10.0
    """Side of the square navigation area in m (paper)."""
    circle_radius: float = 4.0
    """Radius of the crossing circle in m (paper)."""
    circle_noise: float = 0.5
    """Half-width of the uniform noise added to each coordinate of circle starts, in m (CrowdNav)."""
    placement_gap: float = 0.2
    """Extra clearance beyond 2r required between starts/goals at placement, in m (CrowdNav)."""
    placement_max_tries: int = 1000
    """Rejection-sampling attempts per human before placement gives up with an error."""
    kinematics: str = "holonomic"
    """``holonomic`` (the paper's 81 actions) or ``unicycle`` (heading changes, documented option)."""
    orca_neighbor_dist: float = 10.0
    """ORCA neighbour radius in m (CrowdNav)."""
    orca_max_neighbors: int = 10
    """ORCA neighbour count (CrowdNav)."""
    orca_time_horizon: float = 5.0
    """ORCA time horizon in s (CrowdNav)."""
    orca_radius_padding: float = 0.01
    """Radius padding ORCA agents use, in m (CrowdNav pads by 0.01)."""
    d_safe: float = 0.2
    """Social safety distance d_safe in m: closer than this (surface to surface) is a discomfort
    event (paper, CrowdNav). The same constant as ``RewardConfig.d_safe`` (eq. 22); an
    ``ExperimentConfig`` keeps the two equal (``LINKED``)."""
    robot_start: tuple[float, float] = (0.0, -4.0)
    """Robot start position in m (8 m from the goal, paper)."""
    robot_goal: tuple[float, float] = (0.0, 4.0)
    """Robot goal position in m."""
    human_mode: str = "orca"
    """Real scenes: ``replay`` (the recorded people, who cannot react) or ``orca`` (ORCA humans
    seeded from the recording); simulated scenes: ``orca`` only (``HUMAN_MODES``)."""
    sensing_range: float = 10.0
    """Real scenes: robot centre to pedestrian centre within which a pedestrian can be seen, m."""
    robot_visible: bool = False
    """Real scenes in ``orca`` mode: whether the ORCA humans see the robot (the simulator's cannot)."""

    @property
    def real(self) -> bool:
        """A recorded crowd (``REAL_SCENES``) rather than a simulated one."""
        return self.scenario in REAL_SCENES

    def __post_init__(self) -> None:
        scenes = SCENARIOS + REAL_SCENES
        require(self.scenario in scenes, f"scenario={self.scenario!r}; allowed: {scenes}")
        require(self.human_mode in HUMAN_MODES, f"human_mode={self.human_mode!r}; allowed: {HUMAN_MODES}")
        require(
            self.real or (self.human_mode == "orca" and not self.robot_visible),
            f"human_mode={self.human_mode!r}, robot_visible={self.robot_visible!r}: a simulated scene "
            "has ORCA humans who cannot see the robot (only real scenes take other modes)",
        )
        require(self.kinematics in KINEMATICS, f"kinematics={self.kinematics!r}; allowed: {KINEMATICS}")
        for name in ("num_circle_humans", "num_square_humans"):
            value = getattr(self, name)
            require(isinstance(value, int) and value >= 0, f"{name}={value!r}; must be an int >= 0")
        require(self.num_humans >= 1, f"num_humans={self.num_humans}; need at least 1 human")
        for name in (
            "time_step",
            "time_limit",
            "robot_radius",
            "human_radius",
            "v_pref",
            "square_width",
            "circle_radius",
            "orca_time_horizon",
            "sensing_range",
        ):
            value = getattr(self, name)
            require(value > 0, f"{name}={value!r}; must be > 0")
        for name in (
            "circle_noise",
            "placement_gap",
            "orca_neighbor_dist",
            "orca_radius_padding",
            "d_safe",
        ):
            value = getattr(self, name)
            require(value >= 0, f"{name}={value!r}; must be >= 0")
        require(
            self.placement_max_tries >= 1, f"placement_max_tries={self.placement_max_tries}; must be >= 1"
        )
        require(self.orca_max_neighbors >= 0, f"orca_max_neighbors={self.orca_max_neighbors}; must be >= 0")
        require(
            self.time_limit >= self.time_step,
            f"time_limit={self.time_limit}; must be >= time_step={self.time_step}",
        )

    @property
    def num_humans(self) -> int:
        """Total number of humans N."""
        return self.num_circle_humans + self.num_square_humans

    @property
    def max_steps(self) -> int:
        """Steps until timeout."""
        return int(round(self.time_limit / self.time_step))


GENERAL_DENSE = EnvConfig(scenario="general_dense", num_circle_humans=5, time_limit=25.0)
"""Paper's general dense scene: 5 circle-crossing humans who re-sample goals (25 s limit)."""
DENSE = EnvConfig(scenario="dense", num_circle_humans=5, num_square_humans=5, time_limit=30.0)
"""Paper's dense scene: 5 circle + 5 square-crossing humans (30 s limit, as RGL/SG-D3QN)."""
CROWDNAV_CLASSIC = EnvConfig(
    scenario="crowdnav_classic", num_circle_humans=5, humans_stop_at_goal=True, time_limit=25.0
)
"""CrowdNav/SARL papers' setting: 5 circle-crossing humans who stop at their goals."""
PRESETS: dict[str, EnvConfig] = {
    "general_dense": GENERAL_DENSE,
    "dense": DENSE,
    "crowdnav_classic": CROWDNAV_CLASSIC,
}
TRANSFER_FROM: dict[str, str] = {"crowdnav_classic": "general_dense"}
"""Scenes without checkpoints of their own: their robots are those trained on another scene."""
REAL_PRESETS: dict[str, EnvConfig] = {
    name: EnvConfig(scenario=name, num_circle_humans=5, time_limit=25.0, human_mode="replay")
    for name in REAL_SCENES
}
"""The recorded crowds, replayed, seen through 5 slots (a 10-human policy sets
``num_circle_humans=10``): the 25 s limit of the simulator's route of the same 8 m."""


def scenario_config(name: str, **overrides: Any) -> EnvConfig:
    """Return the preset ``EnvConfig`` for a scene name, optionally with fields replaced."""
    presets = PRESETS | REAL_PRESETS
    if name not in presets:
        raise ValueError(f"unknown scenario {name!r}; allowed: {tuple(presets)}")
    return dataclasses.replace(presets[name], **overrides) if overrides else presets[name]
