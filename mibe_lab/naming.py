"""What a trained run is called and where its shipped files live: defined once, for every layer.

A run ships under a *name*: a method (``cadrl`` ... ``mibe``), an ablation network
(``ABLATIONS``), a study run, or any of these for another training seed, ``<name>_seed<k>``
(seed 0 is the bare name). Its files sit in ``<data>/checkpoints/<scene>/`` (``settings.DATA_DIR``
or ``MIBE_LAB_DATA``'s root):

* ``<name>.pt``: the acting weights (``checkpoint.export_checkpoint``);
* ``<name>.json``: the run's config, version and commit;
* ``<name>_train_log.csv`` / ``<name>_val_log.csv``: its training and validation logs.
"""

from __future__ import annotations

from pathlib import Path

from mibe_lab import settings
from mibe_lab.config import LEARNED_METHODS

SEEDS = (0, 1, 2)
"""Training seeds of every method and ablation network of the campaign."""
SEED_MARK = "_seed"
SHIPPED_FILES = {"checkpoint": ".pt", "config": ".json", "train": "_train_log.csv", "val": "_val_log.csv"}
"""The files of a shipped run, by kind: the suffix after its name."""
ABLATIONS: dict[str, tuple[bool, str]] = {
    "mibe_plain_position": (False, "mibe_position"),
    "mibe_plain": (False, "mibe"),
    "mibe_position": (True, "mibe_position"),
    "mibe": (True, "mibe"),
}
"""The paper's ablation networks (Tables 3-4), by shipped name: ``(net.multi_interaction,
reward.kind)``: ``plain`` has ``net.multi_interaction`` off, ``position`` is the reward without the
direction term (eq. 23 alone). With
planning on or off at evaluation they give all 8 Network / Reward / Action combinations; ``mibe``
itself is the full method."""


def run_name(name: str, seed: int) -> str:
    """The shipped name of ``name``'s training seed ``seed``: ``name`` itself for seed 0."""
    if not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed={seed!r}; must be an int >= 0")
    return name if seed == 0 else f"{name}{SEED_MARK}{seed}"


def shipped_base(name: str) -> str:
    """A shipped name without its seed suffix (``mibe_seed2`` -> ``mibe``)."""
    return name.split(SEED_MARK)[0]


def seed_of(name: str) -> int:
    """The training seed of a shipped name (``mibe`` 0, ``mibe_seed2`` 2; ORCA, untrained, 0)."""
    return int(name.split(SEED_MARK)[1]) if SEED_MARK in name else 0


def is_seed_copy(name: str) -> bool:
    """Whether ``name`` is a run of another training seed than 0."""
    return seed_of(name) != 0


def method_of(name: str) -> str:
    """The method a shipped name belongs to.

    Ablation networks, MIBE-DRL's variants (``mibe_<variant>``, the direction study's extension)
    and seed copies of MIBE-DRL are ``mibe``; ``sg_dqn_seed1`` is ``sg_dqn``; a method's own name
    is itself.
    """
    base = shipped_base(name)
    return "mibe" if base in ABLATIONS or base.startswith("mibe_") else base


def ablation_name(multi_interaction: bool, reward_kind: str) -> str:
    """The shipped name of the ablation network with these switches."""
    for name, switches in ABLATIONS.items():
        if switches == (multi_interaction, reward_kind):
            return name
    raise ValueError(
        f"no ablation network has multi_interaction={multi_interaction!r}, "
        f"reward_kind={reward_kind!r}; allowed: {list(ABLATIONS.values())}"
    )


def checkpoints_dir(scene: str, data_dir: Path | None = None) -> Path:
    """``<data>/checkpoints/<scene>``: where ``scene``'s runs ship."""
    return Path(data_dir or settings.DATA_DIR) / "checkpoints" / scene


def shipped_file(scene: str, name: str, kind: str = "checkpoint", data_dir: Path | None = None) -> Path:
    """The shipped file of ``kind`` (``SHIPPED_FILES``) of run ``name`` on ``scene``."""
    if kind not in SHIPPED_FILES:
        raise ValueError(f"kind={kind!r}; allowed: {list(SHIPPED_FILES)}")
    return checkpoints_dir(scene, data_dir) / f"{name}{SHIPPED_FILES[kind]}"


def checkpoint_path(scene: str, name: str, data_dir: Path | None = None) -> Path:
    """``<data>/checkpoints/<scene>/<name>.pt``."""
    return shipped_file(scene, name, "checkpoint", data_dir)


def shipped_names(scene: str, data_dir: Path | None = None) -> list[str]:
    """Every checkpoint shipped for ``scene`` (methods, ablation networks, seed copies), sorted."""
    folder = checkpoints_dir(scene, data_dir)
    return sorted(p.stem for p in folder.glob("*.pt")) if folder.exists() else []


def is_campaign_name(name: str) -> bool:
    """Whether ``name`` is a run of the equal-experience campaign (any seed).

    A learned method or an ablation network (``ABLATIONS``); not an extension beyond the paper
    such as the direction study's ``mibe_zeta0025``.
    """
    return shipped_base(name) in (*LEARNED_METHODS, *ABLATIONS)


def campaign_names(scene: str, data_dir: Path | None = None) -> list[str]:
    """``shipped_names`` of the campaign's runs only (``is_campaign_name``)."""
    return [n for n in shipped_names(scene, data_dir) if is_campaign_name(n)]


EXTENSION_MARK = " (extension)"
"""Appended to an extension's row name in the tables it shares with the paper's methods."""


def extension_bases(scene: str, data_dir: Path | None = None) -> list[str]:
    """The runs beyond the paper shipped for ``scene`` (not ``is_campaign_name``), by base name, sorted.

    Each counts once its seed 0 has shipped, as a method's row does (``mibe_zeta0025``, whose
    ``mibe_zeta0025_seed1`` then joins it as another seed).
    """
    names = set(shipped_names(scene, data_dir))
    return sorted({shipped_base(n) for n in names if not is_campaign_name(n) and shipped_base(n) in names})


def extension_row(base: str) -> str:
    """The row name of extension ``base`` in a table beside the paper's methods."""
    return base + EXTENSION_MARK
