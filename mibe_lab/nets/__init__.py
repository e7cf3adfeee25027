"""Value and Q networks of every method, and the state predictor the planners roll forward.

All networks read the robot-centric features of ``base`` (``(B, T, 6)`` robot, ``(B, T, N, 7)``
humans, ``(B, T, N)`` mask). ``NETWORKS`` maps method names to classes; each class says what it
returns (``kind``: ``"value"`` for one-step lookahead, ``"q"`` for 81 Q values) and whether it
carries a memory between steps (``recurrent``).

| name | class | kind | recurrent |
|---|---|---|---|
| cadrl | ``CADRL`` | value | no |
| lstm_rl | ``LSTMRL`` | value | no |
| sarl | ``SARL`` | value | no |
| rgl | ``RGL`` | q | no |
| sg_dqn | ``SGDQN`` | q | no |
| mibe | ``MIBE`` | q | yes (no for the ``multi_interaction=False`` ablation) |
"""

from __future__ import annotations

from torch import nn

from mibe_lab.config import NetConfig
from mibe_lab.nets.base import DuelingHead, Features, QNetwork, ValueNetwork, featurize
from mibe_lab.nets.cadrl import CADRL
from mibe_lab.nets.lstm_rl import LSTMRL
from mibe_lab.nets.mibe import MIBE
from mibe_lab.nets.rgl import RGL
from mibe_lab.nets.sarl import SARL
from mibe_lab.nets.sg_dqn import SGDQN
from mibe_lab.nets.state_predictor import ConstantVelocityPredictor, StatePredictor

NETWORKS: dict[str, type[nn.Module]] = {
    "cadrl": CADRL,
    "lstm_rl": LSTMRL,
    "sarl": SARL,
    "rgl": RGL,
    "sg_dqn": SGDQN,
    "mibe": MIBE,
}
"""Network class of every learned method, by policy name."""


def make_network(name: str, net_config: NetConfig | None = None) -> nn.Module:
    """A freshly initialised network for method ``name`` (a key of ``NETWORKS``).

    Args:
        name: method name.
        net_config: sizes (MIBE reads them; the baselines keep their published sizes).

    Returns:
        The network, a ``ValueNetwork`` or ``QNetwork``.
    """
    if name not in NETWORKS:
        raise ValueError(f"unknown network {name!r}; allowed: {tuple(NETWORKS)}")
    return NETWORKS[name](net_config)


__all__ = [
    "CADRL",
    "LSTMRL",
    "MIBE",
    "NETWORKS",
    "RGL",
    "SARL",
    "SGDQN",
    "ConstantVelocityPredictor",
    "DuelingHead",
    "Features",
    "QNetwork",
    "StatePredictor",
    "ValueNetwork",
    "featurize",
    "make_network",
]
