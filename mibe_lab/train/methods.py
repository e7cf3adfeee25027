"""Each learned method's published training recipe, as a default ``ExperimentConfig``.

| method  | network | acts by                         | reward    | imitation warm start |
|---------|---------|---------------------------------|-----------|----------------------|
| cadrl   | value   | one-step lookahead (CrowdNav)   | crowdnav  | yes (CrowdNav)       |
| lstm_rl | value   | one-step lookahead              | crowdnav  | yes (CrowdNav)       |
| sarl    | value   | one-step lookahead              | crowdnav  | yes (CrowdNav)       |
| rgl     | Q       | tree search, w = 2, d = 2 (RGL) | crowdnav  | yes (RGL)            |
| sg_dqn  | Q       | tree search, w = 10, d = 2 (SG) | sg_dqn    | no (SG-D3QN)         |
| mibe    | Q       | tree search, w = 2, d = 5       | mibe      | no (paper is silent) |

Planning as the authors publish it, in our depth convention (d = 1 is argmax Q, d = 2 one level of
look-ahead): RGL's planning preset (``mp_separate_dp``) expands 2 actions one level deep
(its ``planning_depth = 2``); SG-D3QN's default expands the top 10 actions one level deep (its
``planning_depth = 1``, whose blend ``(Q + r + gamma_bar max Q') / 2`` is eq. 25 at d = 2).
Checkpoints keep the planning they were trained with in their config. Ablations of
MIBE are switches on its config: ``net.multi_interaction`` (Network), ``reward.kind`` ``mibe`` vs
``mibe_position`` (Reward) and ``plan.enabled`` / ``width`` / ``depth`` (Action).
"""

from __future__ import annotations

import dataclasses
from typing import Any

from mibe_lab import settings
from mibe_lab.config import (
    LEARNED_METHODS,
    Q_METHODS,
    VALUE_METHODS,
    ExperimentConfig,
    NetConfig,
    PlanConfig,
    RewardConfig,
    TrainConfig,
    apply_overrides,
    scenario_config,
)
from mibe_lab.naming import ablation_name

__all__ = ["LEARNED_METHODS", "Q_METHODS", "VALUE_METHODS"]  # the names, defined in config
REWARD_OF = {
    "cadrl": "crowdnav",
    "lstm_rl": "crowdnav",
    "sarl": "crowdnav",
    "rgl": "crowdnav",
    "sg_dqn": "sg_dqn",
    "mibe": "mibe",
}
IMITATION = {"cadrl": True, "lstm_rl": True, "sarl": True, "rgl": True, "sg_dqn": False, "mibe": False}
PLAN_OF = {
    "rgl": PlanConfig(width=2, depth=2),
    "sg_dqn": PlanConfig(width=10, depth=2),
    "mibe": PlanConfig(width=2, depth=5),
}


def uses_imitation(method: str) -> bool:
    """Whether the method's authors warm-started it by imitating ORCA."""
    return IMITATION[method]


def default_config(
    method: str,
    scenario: str = "general_dense",
    seed: int = 0,
    *,
    multi_interaction: bool = True,
    reward_kind: str | None = None,
    **train_overrides: Any,
) -> ExperimentConfig:
    """The default experiment for ``method`` on ``scenario``; ``train_overrides`` edit TrainConfig.

    ``multi_interaction`` and ``reward_kind`` are MIBE's ablation switches (``naming.ABLATIONS``); other
    methods keep their own network and reward and reject them.
    """
    if method not in LEARNED_METHODS:
        raise ValueError(f"method={method!r} is not a learned method; allowed: {LEARNED_METHODS}")
    if method != "mibe" and (not multi_interaction or reward_kind is not None):
        raise ValueError(
            f"the ablation switches (multi_interaction, reward_kind) apply to mibe "
            f"only, not method={method!r}"
        )
    kind = REWARD_OF[method] if reward_kind is None else reward_kind
    if method == "mibe":
        ablation_name(multi_interaction, kind)  # validates the combination
    env = scenario_config(scenario)
    train = dataclasses.replace(TrainConfig(), **train_overrides)
    plan = PLAN_OF.get(method, PlanConfig(enabled=False, depth=1, width=1))
    return ExperimentConfig(
        method=method,
        seed=seed,
        env=env,
        reward=RewardConfig(kind=kind),
        net=NetConfig(multi_interaction=multi_interaction),
        plan=plan,
        train=train,
    )


def run_config(
    method: str,
    scenario: str = "general_dense",
    seed: int = 0,
    *,
    multi_interaction: bool = True,
    reward_kind: str | None = None,
    budget: dict[str, Any] | None = None,
    set_items: tuple[str, ...] | list[str] = (),
) -> ExperimentConfig:
    """The config ``mibe-lab train`` trains with.

    ``default_config`` with the ``budget`` fields of TrainConfig (over the fast-mode budget
    ``settings.FAST_TRAIN`` when ``MIBE_LAB_FAST`` is on), then the ``--set`` items.
    """
    budget = dict(budget or {})
    if settings.FAST:
        budget = {**settings.FAST_TRAIN, **budget}
    config = default_config(
        method, scenario, seed, multi_interaction=multi_interaction, reward_kind=reward_kind, **budget
    )
    return apply_overrides(config, list(set_items))
