"""The safety shield's config (``mibe_lab.policies.shield``), and its setting per scene.

The shield is this package's, not the paper's: its defaults and the per-scene settings were
chosen on validation crowds, never on test crowds.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from mibe_lab.config.env import TRANSFER_FROM
from mibe_lab.config.registries import require

SHIELD_PREDICTIONS = ("constant_velocity", "learned")
SHIELD_FALLBACKS = ("widest", "latest")


@dataclass(frozen=True)
class ShieldConfig:
    """The safety shield around a policy (``mibe_lab.policies.shield``); ours, not the paper's.

    The defaults were chosen on validation crowds (notebook 13 shows the sweep), never on test crowds.
    """

    horizon_steps: int = 4
    """Look-ahead in time steps (x dt = 1 s at dt 0.25): how long the robot is assumed to hold a
    candidate velocity while the predicted humans walk on."""
    margin: float = 0.0
    """Extra clearance in m on both tests: a sweep is rejected if it comes closer than
    ``d_safe + margin`` (first test) or ``margin`` (second, contact) to a predicted human."""
    prediction: str = "constant_velocity"
    """How humans are predicted over the horizon: ``constant_velocity`` or ``learned`` (the wrapped
    Q policy's state predictor, or one passed to the shield; one network call per step)."""
    fallback: str = "widest"
    """What the shield takes where no candidate passes even the contact test: ``widest``, the
    largest smallest clearance over the horizon; ``latest``, the latest predicted contact (the
    most steps of the horizon clear of contact), then the widest."""

    @property
    def label(self) -> str:
        """``horizon 4, margin 0.0, constant_velocity, widest``: what a stored evaluation records."""
        return f"horizon {self.horizon_steps}, margin {self.margin}, {self.prediction}, {self.fallback}"

    def __post_init__(self) -> None:
        require(
            isinstance(self.horizon_steps, int)
            and not isinstance(self.horizon_steps, bool)
            and self.horizon_steps >= 1,
            f"shield horizon_steps={self.horizon_steps!r}; must be an int >= 1",
        )
        require(self.margin >= 0, f"shield margin={self.margin!r}; must be >= 0")
        require(
            self.prediction in SHIELD_PREDICTIONS,
            f"shield prediction={self.prediction!r}; allowed: {SHIELD_PREDICTIONS}",
        )
        require(
            self.fallback in SHIELD_FALLBACKS,
            f"shield fallback={self.fallback!r}; allowed: {SHIELD_FALLBACKS}",
        )


SHIELD_SETTINGS: dict[str, dict[str, Any]] = {
    "general_dense": {"horizon_steps": 8, "fallback": "widest"},
    "dense": {"horizon_steps": 4, "fallback": "latest"},
}
"""The shield's setting per simulated scene, where ``mibe_lab.results.shield_sweep`` chose one on
validation crowds (``data/results/shield_sweep.md``); a scene not named takes ``ShieldConfig()``."""


def shield_config(scene: str) -> ShieldConfig:
    """The shield setting of ``scene``: the sweep's choice (``SHIELD_SETTINGS``), else the default.

    A scene whose robots were trained on another (``TRANSFER_FROM``) takes that scene's setting:
    the robot carries its shield with it.
    """
    return ShieldConfig(**SHIELD_SETTINGS.get(TRANSFER_FROM.get(scene, scene), {}))
