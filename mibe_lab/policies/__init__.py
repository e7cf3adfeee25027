"""Robot policies by name (CrowdNav-style registry)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from mibe_lab.config import EnvConfig
from mibe_lab.policies.base import Policy
from mibe_lab.policies.orca import OrcaPolicy

_REGISTRY: dict[str, Callable[..., Policy]] = {"orca": OrcaPolicy}
METHODS = ("orca", "cadrl", "lstm_rl", "sarl", "rgl", "sg_dqn", "mibe")
"""Every method the package compares; learned ones load from a checkpoint."""


def register(name: str, factory: Callable[..., Policy]) -> None:
    """Add a policy factory ``factory(env_config, **kwargs)`` under ``name``."""
    _REGISTRY[name] = factory


def make_policy(name: str, config: EnvConfig, **kwargs: Any) -> Policy:
    """Build the policy ``name`` for the scene ``config``.

    Learned methods need ``checkpoint=PATH`` (plus optional ``planning_depth``, ``planning_width``,
    ``planning``), see ``mibe_lab.policies.loading.policy_from_checkpoint``.
    """
    if name in _REGISTRY:
        return _REGISTRY[name](config, **kwargs)
    if name in METHODS:
        if "checkpoint" not in kwargs:
            raise ValueError(f"policy {name!r} is learned: pass checkpoint=PATH")
        from mibe_lab.policies.loading import policy_from_checkpoint

        return policy_from_checkpoint(kwargs.pop("checkpoint"), config, method=name, **kwargs)
    raise ValueError(f"unknown policy {name!r}; available: {list(METHODS)}")


__all__ = ["METHODS", "OrcaPolicy", "Policy", "make_policy", "register"]
