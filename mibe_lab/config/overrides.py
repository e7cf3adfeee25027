"""``--set section.field=value``: edits of an experiment's config, the linked constants kept equal."""

from __future__ import annotations

import dataclasses
import json
from typing import Any

from mibe_lab.config.experiment import ExperimentConfig, linked_fields


def apply_overrides(config: ExperimentConfig, items: list[str] | tuple[str, ...]) -> ExperimentConfig:
    """``config`` with ``section.field=value`` items applied (``reward.apf_distance=centre``).

    Values are read as JSON (numbers, ``true``/``false``, quoted or bare strings); each component
    validates its new values as usual.

    Raises:
        ValueError: naming an item that is malformed or names an unknown section or field.
    """
    parts = {"env", "reward", "net", "plan", "train"}
    changes: dict[str, dict[str, Any]] = {}
    for item in items:
        key, sep, text = item.partition("=")
        section, dot, name = key.strip().partition(".")
        if not sep or not dot or section not in parts:
            raise ValueError(
                f"override {item!r}; expected section.field=value with section in {sorted(parts)}"
            )
        fields = {f.name for f in dataclasses.fields(getattr(config, section))}
        if name not in fields:
            raise ValueError(f"override {item!r}: {section} has no field {name!r}; allowed: {sorted(fields)}")
        try:
            value = json.loads(text)
        except json.JSONDecodeError:
            value = text.strip()
        for linked_section, linked_name in linked_fields((section, name)):
            earlier = changes.get(linked_section, {}).get(linked_name, value)
            if earlier != value and (linked_section, linked_name) != (section, name):
                raise ValueError(
                    f"override {item!r} contradicts {linked_section}.{linked_name}={earlier!r}: "
                    "they are one paper constant"
                )
            changes.setdefault(linked_section, {})[linked_name] = value
    return dataclasses.replace(
        config,
        **{
            section: dataclasses.replace(getattr(config, section), **values)
            for section, values in changes.items()
        },
    )
