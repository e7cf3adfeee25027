"""The learning side's configs (reward, network, tree search, training) and the experiment.

Every default is the paper's "Implementation details" value where the paper gives one, otherwise the
CrowdNav family's (``docs/reference_facts.md``) and marked as such.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from typing import Any

from mibe_lab.config.env import EnvConfig
from mibe_lab.config.migration import migrate
from mibe_lab.config.registries import (
    APF_DISTANCES,
    ATTRACTIONS,
    CHECKPOINT_SELECT,
    COLLISION_TERMS,
    DIRECTION_FORMS,
    LOSSES,
    MEMORIES,
    NUM_ROOT_SEEDS,
    PHASE_SEEDS,
    REWARD_KINDS,
    SEED_STRIDE,
    require,
)


@dataclass(frozen=True)
class RewardConfig:
    """Reward constants (eq. 12-24) and the baselines' own rewards, selected by ``kind``."""

    kind: str = "mibe"
    """``mibe`` (eq. 24: direction + position), ``mibe_position`` (eq. 23 only), ``crowdnav``, ``sg_dqn``."""
    delta: float = 1.0
    """Attractive potential constant delta (eq. 12, paper)."""
    phi: float = 1.0
    """Repulsive potential constant phi (eq. 13, paper)."""
    d_huma: float = 3.0
    """Influence radius of a human d_huma in m (eq. 13, paper); ``NetConfig.d_huma`` is the same
    constant."""
    zeta: float = 0.1
    """Direction reward weight zeta (eq. 17, paper)."""
    varsigma: float = 1.0
    """Reward on reaching the goal (eq. 18, paper)."""
    vartheta: float = 0.1
    """Scale of the progress reward (eq. 18, paper)."""
    tau: float = -0.25
    """Collision penalty (eq. 20, paper)."""
    d_safe: float = 0.2
    """Social safety distance in m (eq. 22, paper); ``EnvConfig.d_safe`` is the same constant."""
    apf_distance: str = "surface"
    """How eq. 13/15 read ``d_i`` and ``d_huma`` (``APF_DISTANCES``): ``surface`` (surface to surface,
    as eq. 20/22 use ``d_i``; ``d_huma`` = 3 m is then 3.6 m between centres) or ``centre`` (centre to
    centre, as the angular pedestrian grid reads the same ``d_huma``)."""
    collision_terms: str = "tau_only"
    """What the position reward pays on a collision step (``COLLISION_TERMS``): ``tau_only`` (the
    CrowdNav family: the penalty alone) or ``literal`` (eq. 19-23 as written: progress + tau +
    safety, where the safety term reads the penetration depth)."""
    attraction: str = "linear"
    """The attractive force of the direction reward's field (``ATTRACTIONS``): ``linear`` (eq. 14,
    ``delta (g - p_0)``, whose size ``delta d_g`` dwarfs the repulsion far from the goal) or ``unit``
    (an extension: ``delta`` times the unit vector to the goal, the conic potential
    ``delta d_g``, so that repulsion can bend the field along the whole route)."""
    direction_form: str = "heading"
    """What the direction reward charges (``DIRECTION_FORMS``): ``heading`` (eq. 17,
    ``-zeta |theta_resu - theta_0| / pi``, whatever the speed) or ``progress`` (an extension:
    ``zeta (v . F_hat) / v_pref - zeta``, the velocity's progress along the field, so that stopping
    costs ``zeta`` per step and a 45-degree full-speed sidestep about ``0.29 zeta``)."""
    crowdnav_success: float = 1.0
    """CrowdNav: success reward."""
    crowdnav_collision: float = -0.25
    """CrowdNav: collision penalty."""
    crowdnav_discomfort_factor: float = 0.5
    """CrowdNav: discomfort penalty (d_min - 0.2) * factor * dt."""
    sg_success: float = 0.25
    """SG-D3QN: success reward."""
    sg_collision: float = -0.25
    """SG-D3QN: collision penalty."""
    sg_progress: float = 0.2
    """SG-D3QN: progress factor on (d_prev - d_next)."""
    sg_discomfort_factor: float = 1.0
    """SG-D3QN: factor on the sum over close humans of (d - 0.2)."""

    def __post_init__(self) -> None:
        require(self.kind in REWARD_KINDS, f"reward kind={self.kind!r}; allowed: {REWARD_KINDS}")
        for name in ("d_huma", "d_safe"):
            require(getattr(self, name) > 0, f"{name}={getattr(self, name)!r}; must be > 0")
        for name in ("delta", "phi", "zeta", "vartheta"):
            require(getattr(self, name) >= 0, f"{name}={getattr(self, name)!r}; must be >= 0")
        require(
            self.apf_distance in APF_DISTANCES,
            f"apf_distance={self.apf_distance!r}; allowed: {APF_DISTANCES}",
        )
        require(
            self.collision_terms in COLLISION_TERMS,
            f"collision_terms={self.collision_terms!r}; allowed: {COLLISION_TERMS}",
        )
        require(self.attraction in ATTRACTIONS, f"attraction={self.attraction!r}; allowed: {ATTRACTIONS}")
        require(
            self.direction_form in DIRECTION_FORMS,
            f"direction_form={self.direction_form!r}; allowed: {DIRECTION_FORMS}",
        )


@dataclass(frozen=True)
class NetConfig:
    """Network sizes shared by the learned methods (MIBE: APG -> GRU -> GAT -> dueling Q)."""

    apg_sectors: int = 12
    """U, sectors of the angular pedestrian grid (eq. 5-6, paper)."""
    d_huma: float = 3.0
    """Influence radius of a human d_huma in m: the angular pedestrian grid's radius (eq. 5-6,
    paper). The same constant as ``RewardConfig.d_huma`` (eq. 13); an ``ExperimentConfig`` keeps the
    two equal (``LINKED``)."""
    embed_dim: int = 64
    """Width of the embedding F (eq. 7-8)."""
    hidden_dim: int = 64
    """GRU hidden size / node feature width M."""
    gat_layers: int = 2
    """Stacked graph-attention layers (eq. 9-11), with residuals."""
    multi_interaction: bool = True
    """Ablation switch: True = APG + GRU + GAT; False = plain GAT over robot/human states."""

    def __post_init__(self) -> None:
        for name in ("apg_sectors", "embed_dim", "hidden_dim", "gat_layers"):
            require(getattr(self, name) >= 1, f"{name}={getattr(self, name)!r}; must be >= 1")
        require(self.d_huma > 0, f"d_huma={self.d_huma!r}; must be > 0")


@dataclass(frozen=True)
class PlanConfig:
    """Tree-search planning (eq. 25)."""

    width: int = 2
    """w, actions expanded per node (paper)."""
    depth: int = 5
    """d, planning depth; d = 1 is plain argmax Q (paper)."""
    enabled: bool = True
    """Ablation switch "Action": False acts greedily on Q."""

    def __post_init__(self) -> None:
        require(self.width >= 1, f"planning width={self.width!r}; must be >= 1")
        require(self.depth >= 1, f"planning depth={self.depth!r}; must be >= 1")


@dataclass(frozen=True)
class TrainConfig:
    """DQN training (paper: Adam lr 1e-3, gamma 0.9; the rest from the CrowdNav family or ours)."""

    gamma: float = 0.9
    """Discount; per step it is gamma ** (dt * v_pref) (eq. 4, paper)."""
    lr: float = 1e-3
    """Adam learning rate (paper)."""
    episodes: int = 10000
    """RL episodes (CrowdNav family)."""
    batch_size: int = 100
    """Minibatch size (CrowdNav family)."""
    replay_size: int = 100_000
    """Replay capacity (CrowdNav family)."""
    epsilon_start: float = 0.5
    """Initial exploration rate (CrowdNav family)."""
    epsilon_end: float = 0.1
    """Final exploration rate (CrowdNav family)."""
    epsilon_decay_episodes: int = 4000
    """Episodes of linear epsilon decay (CrowdNav family)."""
    num_envs: int = 16
    """Episodes collected side by side, stepped as one batch (ours: batched collection)."""
    updates_per_step: float = 2.0
    """Gradient updates per batched environment step, the same for every method (ours; CrowdNav
    does 100 per episode). 2 was decided by the recipe study on validation crowds: with the window
    memory, 1.000 held-out success on general_dense and 0.870 on dense (one seed each), against 0.970
    and 0.675 with 1 update (two seeds each). Earlier runs used 1; their stored configs say so."""
    warmup_transitions: int = 1000
    """Transitions collected before the first update."""
    target_update: int = 500
    """Gradient updates between target-network syncs."""
    history: int = 4
    """Steps of history per replay window (recurrent networks train on these sequences)."""
    eval_interval: int = 500
    """Training episodes between validation runs."""
    val_episodes: int = 100
    """Validation episodes (CrowdNav family)."""
    checkpoint_interval: int = 200
    """Training episodes between checkpoints (for resume)."""
    imitation_episodes: int = 2000
    """ORCA demonstration episodes for the imitation warm start (methods that use one)."""
    imitation_epochs: int = 10
    """Passes over the demonstrations."""
    predictor_lr: float = 1e-3
    """Adam learning rate of the state predictor (environment model)."""
    plan_while_training: bool = False
    """Act with tree search while collecting (slower); otherwise greedy on Q, planning at test."""
    validate_with_planning: bool = True
    """Validate (and so pick ``best.pt``) with the tree search the method is tested with; False
    validates greedily on Q (a cheaper proxy)."""
    memory: str = "window"
    """Recurrent networks' memory when acting, in collection, validation and test alike
    (``MEMORIES``): ``window`` rebuilds it at every step from the last ``history`` states, exactly the
    input the network trains on; ``episode`` carries it through the whole episode."""
    loss: str = "mse"
    """TD loss (``LOSSES``): ``mse`` (CrowdNav family) or ``huber`` (smooth L1, delta 1)."""
    checkpoint_select: str = "success_then_time"
    """How ``best.pt`` is chosen among the validations (``CHECKPOINT_SELECT``):
    ``success_then_time`` keeps the highest validation success, and among equal successes the
    shorter mean navigation time; ``success`` keeps the first validation with the highest success.
    With 100 validation crowds a good run reaches 1.00 early and often (SARL on general_dense at
    episode 1,000 of 10,000), so the first-best rule ships an early, slow checkpoint of a run
    that went on learning; the paper ranks methods by time at equal success."""
    max_minutes: float = 0.0
    """Stop after this much wall time (0 = no limit); the run stays resumable."""

    def __post_init__(self) -> None:
        require(0 < self.gamma <= 1, f"gamma={self.gamma!r}; allowed: 0 < gamma <= 1")
        require(self.lr > 0, f"lr={self.lr!r}; must be > 0")
        for name in (
            "episodes",
            "batch_size",
            "replay_size",
            "num_envs",
            "history",
            "eval_interval",
            "val_episodes",
            "checkpoint_interval",
            "target_update",
        ):
            require(getattr(self, name) >= 1, f"{name}={getattr(self, name)!r}; must be >= 1")
        require(
            0 <= self.epsilon_end <= 1 and 0 <= self.epsilon_start <= 1,
            f"epsilon_start={self.epsilon_start!r}, epsilon_end={self.epsilon_end!r}; allowed 0..1",
        )
        require(self.updates_per_step >= 0, f"updates_per_step={self.updates_per_step!r}; must be >= 0")
        require(self.memory in MEMORIES, f"memory={self.memory!r}; allowed: {MEMORIES}")
        require(self.loss in LOSSES, f"loss={self.loss!r}; allowed: {LOSSES}")
        require(
            self.checkpoint_select in CHECKPOINT_SELECT,
            f"checkpoint_select={self.checkpoint_select!r}; allowed: {CHECKPOINT_SELECT}",
        )
        require(self.warmup_transitions >= 0, f"warmup_transitions={self.warmup_transitions!r}; must be >= 0")
        require(self.max_minutes >= 0, f"max_minutes={self.max_minutes!r}; must be >= 0")


def discount_per_step(gamma: float, env: EnvConfig) -> float:
    """Eq. 4's per-step discount, ``gamma_bar = gamma ** (dt * v_pref)``.

    CrowdNav's normalisation: ``gamma`` discounts per metre at the preferred speed, whatever the
    time step.
    """
    return gamma ** (env.time_step * env.v_pref)


@dataclass(frozen=True)
class ExperimentConfig:
    """Everything a run needs: method, seed and the component configs."""

    method: str = "mibe"
    """Policy name in the registry (``orca``, ``cadrl``, ``sarl``, ``mibe``, ...)."""
    seed: int = 0
    """Root seed; every generator derives from it."""
    env: EnvConfig = field(default_factory=EnvConfig)
    reward: RewardConfig = field(default_factory=RewardConfig)
    net: NetConfig = field(default_factory=NetConfig)
    plan: PlanConfig = field(default_factory=PlanConfig)
    train: TrainConfig = field(default_factory=TrainConfig)

    def __post_init__(self) -> None:
        for fields in LINKED:
            values = {f"{section}.{name}": getattr(getattr(self, section), name) for section, name in fields}
            require(
                len(set(values.values())) == 1,
                f"{values} differ; they are one paper constant: set them together "
                "(apply_overrides or --set changes every one of them)",
            )
        require(
            isinstance(self.seed, int) and 0 <= self.seed < NUM_ROOT_SEEDS,
            f"seed={self.seed!r}; allowed: an int in 0..{NUM_ROOT_SEEDS - 1} (root seed S trains on "
            f"crowds {PHASE_SEEDS['train']} + S * {SEED_STRIDE} + i, so a larger one would reuse "
            "validation or test crowds)",
        )

    @property
    def gamma_bar(self) -> float:
        """The per-step discount of this run (``discount_per_step``, eq. 4)."""
        return discount_per_step(self.train.gamma, self.env)

    def to_dict(self) -> dict[str, Any]:
        """Plain nested dict (tuples become lists)."""
        return dataclasses.asdict(self)

    def to_json(self, **kwargs: Any) -> str:
        """JSON text of ``to_dict``."""
        return json.dumps(self.to_dict(), indent=kwargs.pop("indent", 2), **kwargs)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ExperimentConfig:
        """Rebuild from ``to_dict`` output; unknown keys raise ``ValueError``."""
        parts = {
            "env": EnvConfig,
            "reward": RewardConfig,
            "net": NetConfig,
            "plan": PlanConfig,
            "train": TrainConfig,
        }
        kwargs: dict[str, Any] = {}
        for key, value in data.items():
            if key in parts:
                kwargs[key] = build(parts[key], migrate(key, value))
            elif key in ("method", "seed"):
                kwargs[key] = value
            else:
                raise ValueError(f"unknown config key {key!r}; allowed: method, seed, {list(parts)}")
        return cls(**kwargs)

    @classmethod
    def from_json(cls, text: str) -> ExperimentConfig:
        """Rebuild from ``to_json`` output."""
        return cls.from_dict(json.loads(text))


LINKED: tuple[tuple[tuple[str, str], ...], ...] = (
    (("env", "d_safe"), ("reward", "d_safe")),
    (("reward", "d_huma"), ("net", "d_huma")),
)
"""Fields of an ``ExperimentConfig`` that hold one paper constant: d_safe (the simulator's
discomfort event, eq. 22) and d_huma (eq. 13's influence radius, eq. 5-6's grid radius). Each
component config keeps its own copy, so that the simulator, the reward and the networks each need
only their own config (the floors of ``docs/architecture.md``); the experiment requires the copies to agree,
and ``apply_overrides`` sets them together."""


def linked_fields(field_key: tuple[str, str]) -> tuple[tuple[str, str], ...]:
    """``field_key`` and the fields ``LINKED`` ties it to."""
    for fields in LINKED:
        if field_key in fields:
            return fields
    return (field_key,)


def build(kind: type, values: dict[str, Any]) -> Any:
    """A config dataclass of ``kind`` from a dict; unknown fields raise ``ValueError``."""
    names = {f.name for f in dataclasses.fields(kind)}
    unknown = set(values) - names
    if unknown:
        raise ValueError(f"unknown {kind.__name__} fields {sorted(unknown)}; allowed: {sorted(names)}")
    converted = {k: tuple(v) if isinstance(v, list) else v for k, v in values.items()}
    return kind(**converted)
