"""Build a trained policy from a checkpoint (any learned method), with planning overrides."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from mibe_lab.checkpoint import checkpoint_config, load_checkpoint, load_state
from mibe_lab.config import EnvConfig
from mibe_lab.nets import make_network
from mibe_lab.nets.state_predictor import StatePredictor
from mibe_lab.policies.base import Policy
from mibe_lab.policies.learned import QPlanningPolicy, ValueLookaheadPolicy


def policy_from_checkpoint(
    path: str | Path,
    env_config: EnvConfig | None = None,
    *,
    method: str | None = None,
    planning_depth: int | None = None,
    planning_width: int | None = None,
    planning: bool | None = None,
    memory: str | None = None,
) -> Policy:
    """The greedy policy stored in ``path``, acting in ``env_config`` (default: the training scene).

    Args:
        path: a checkpoint written by ``mibe_lab.train`` (``best.pt``, ``last.pt`` or a shipped one).
        env_config: the scene to act in; its humans may differ in number from training.
        method: if given, the checkpoint must hold this method.
        planning_depth: override the tree-search depth d (Q methods).
        planning_width: override the tree-search width w (Q methods).
        planning: force tree search on or off (Q methods).
        memory: ``window`` or ``episode`` memory of a recurrent Q network (``QPlanningPolicy``);
            default: the run's ``TrainConfig.memory``, the memory it collected and validated with
            (``window`` for runs that predate the switch, as they were always tested with it).
            ``window`` rebuilds the memory from the last ``TrainConfig.history`` states, the
            input the network was trained on.

    Raises:
        CheckpointError: if the file is missing, corrupt or holds another method.
    """
    data = load_checkpoint(path, method=method)
    config = checkpoint_config(data)
    env = env_config or config.env
    net = make_network(config.method, config.net)
    load_state(net, data["model"], "model", path)
    net.eval()
    if net.kind == "value":
        return ValueLookaheadPolicy(net, env, config.reward, gamma=config.train.gamma)
    plan = config.plan
    changes = {
        k: v
        for k, v in (("depth", planning_depth), ("width", planning_width), ("enabled", planning))
        if v is not None
    }
    if changes:
        plan = dataclasses.replace(plan, **changes)
    predictor = StatePredictor(dt=env.time_step)
    if "predictor" in data:
        load_state(predictor, data["predictor"], "predictor", path)
    predictor.eval()
    return QPlanningPolicy(
        net,
        predictor,
        env,
        config.reward,
        plan,
        gamma=config.train.gamma,
        memory=memory or config.train.memory,
        window=config.train.history,
    )


def sensed_humans(method: str, config: EnvConfig, checkpoint: str | Path | None = None) -> int:
    """How many pedestrians a policy sees in a real crowd: the humans it was trained among.

    A learned policy's checkpoint says (5 in general_dense, 10 in dense); ORCA sees as many
    neighbours as ``config.orca_max_neighbors`` (RVO2's, 10).

    Raises:
        ValueError: a learned method without a checkpoint.
        CheckpointError: a missing or corrupt checkpoint.
    """
    if method == "orca":
        return config.orca_max_neighbors
    if checkpoint is None:
        raise ValueError(f"method {method!r} is learned: its checkpoint says how many humans it sees")
    return checkpoint_config(load_checkpoint(checkpoint, method=method)).env.num_humans
