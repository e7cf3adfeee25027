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
    """Build the policy registered as ``name`` for the scene ``config``."""
    if name not in _REGISTRY:
        raise ValueError(f"unknown or not yet available policy {name!r}; available: {sorted(_REGISTRY)}")
    return _REGISTRY[name](config, **kwargs)


__all__ = ["METHODS", "OrcaPolicy", "Policy", "make_policy", "register"]
