"""Reading stored configs written by earlier versions: renamed fields and the meaning of absent ones.

Pure dict work, so that every reader of a stored config (``ExperimentConfig.from_dict``) migrates
it the same way.
"""

from __future__ import annotations

from typing import Any

LEGACY: dict[str, dict[str, Any]] = {
    "reward": {"apf_distance": "surface", "collision_terms": "tau_only"},
    "train": {
        "validate_with_planning": False,
        "memory": "window",
        "loss": "mse",
        "checkpoint_select": "success",
    },
}
"""What a stored config that predates a field meant by it: configs written before these switches
existed are read with the behaviour they were trained and tested with (memory: their tests used the
window), whatever the defaults are now."""
RENAMED: dict[str, dict[str, str]] = {
    "env": {"discomfort_dist": "d_safe"},
    "net": {"apg_radius": "d_huma"},
}
"""Old field name -> its name now, per section: stored configs are read under the new names."""


def renamed(section: str, values: dict[str, Any]) -> dict[str, Any]:
    """``values`` of a stored ``section`` under today's field names (``RENAMED``)."""
    names = RENAMED.get(section, {})
    both = [f"{old} and {new}" for old, new in names.items() if old in values and new in values]
    if both:
        raise ValueError(f"{section} config has both {', '.join(both)}: one field under its old and new name")
    return {names.get(k, k): v for k, v in values.items()}


def migrate(section: str, values: dict[str, Any]) -> dict[str, Any]:
    """A stored ``section``'s ``values`` as today's fields: ``LEGACY`` defaults under the renamed ones."""
    return {**LEGACY.get(section, {}), **renamed(section, values)}
