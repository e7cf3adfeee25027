"""Robot policies by method name (``config.METHODS``): ORCA, or a learned method's checkpoint."""

from __future__ import annotations

from typing import Any

from mibe_lab.config import METHODS, EnvConfig
from mibe_lab.policies.base import Policy
from mibe_lab.policies.loading import policy_from_checkpoint
from mibe_lab.policies.orca import OrcaPolicy


def make_policy(name: str, config: EnvConfig, **kwargs: Any) -> Policy:
    """Build the policy ``name`` for the scene ``config``.

    Learned methods need ``checkpoint=PATH`` (plus optional ``planning_depth``, ``planning_width``,
    ``planning``), see ``mibe_lab.policies.loading.policy_from_checkpoint``.
    """
    if name == "orca":
        return OrcaPolicy(config, **kwargs)
    if name in METHODS:
        if "checkpoint" not in kwargs:
            raise ValueError(f"policy {name!r} is learned: pass checkpoint=PATH")

        return policy_from_checkpoint(kwargs.pop("checkpoint"), config, method=name, **kwargs)
    raise ValueError(f"unknown policy {name!r}; available: {list(METHODS)}")


__all__ = ["METHODS", "OrcaPolicy", "Policy", "make_policy"]
