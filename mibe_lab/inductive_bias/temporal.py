"""Temporal interaction module (eq. 7-8): embed every agent's state, then carry it through a GRU.

    M_0^t = G(M_0^{t-1}, F(s_0^t)),     M_i^t = G(M_i^{t-1}, F(s~_i^t))              (eq. 7-8)

Choices:

* **Two embeddings F, one GRU G.** The robot state (6 robot-centric features) and the APG-extended
  human state (7 + U features) have different widths, so each gets its own two-layer MLP ``F`` into
  the common width ``embed_dim``; from there one GRU, shared by robot and humans, as the paper
  writes a single ``G``. Sharing also means every node's memory ``M`` lives in the same space,
  which the attention of eq. 9-11 needs to compare nodes.
* **Nodes.** Node 0 is the robot, nodes 1..N the humans (in input order). All nodes run through the
  GRU as one batch of ``B * (N + 1)`` sequences. Padded humans are *not* masked here: their rows
  evolve on whatever features they carry, and ``graph_attention`` keeps them out of every other
  node's result.
* **Two paths, one GRU.** ``step`` carries the hidden state from one control step to the next
  during an episode; ``forward_window`` runs a whole history window (training from the replay
  buffer). Both call the same ``nn.GRU``, so they give the same numbers (tested to 1e-6).
* ``M`` is the GRU's hidden state itself (``hidden_dim`` wide), as in eq. 7-8, where ``M^{t-1}`` is
  the GRU's memory.
"""

from __future__ import annotations

import torch
from torch import nn

from mibe_lab.config import NetConfig
from mibe_lab.state import HUMAN_FEATURES, ROBOT_FEATURES


def embedding(in_dim: int, out_dim: int) -> nn.Sequential:
    """The fully connected network ``F`` of eq. 7-8: ``in_dim -> out_dim -> out_dim`` with ReLUs."""
    return nn.Sequential(nn.Linear(in_dim, out_dim), nn.ReLU(), nn.Linear(out_dim, out_dim), nn.ReLU())


class TemporalModule(nn.Module):
    """Eq. 7-8: per-agent embeddings followed by a GRU shared by robot and humans.

    Args:
        config: sizes (``embed_dim``, ``hidden_dim``, ``apg_sectors``).
        robot_dim: robot feature width (default 6, ``state.ROBOT_FEATURES``).
        human_dim: human feature width (default 7 + U: robot-centric features plus the APG).
    """

    def __init__(
        self, config: NetConfig | None = None, *, robot_dim: int | None = None, human_dim: int | None = None
    ) -> None:
        super().__init__()
        config = NetConfig() if config is None else config
        self.robot_dim = len(ROBOT_FEATURES) if robot_dim is None else robot_dim
        default_human_dim = len(HUMAN_FEATURES) + config.apg_sectors
        self.human_dim = default_human_dim if human_dim is None else human_dim
        self.hidden_dim = config.hidden_dim
        self.robot_embedding = embedding(self.robot_dim, config.embed_dim)
        self.human_embedding = embedding(self.human_dim, config.embed_dim)
        self.gru = nn.GRU(config.embed_dim, config.hidden_dim, batch_first=True)

    def embed(self, robot_feats: torch.Tensor, human_feats: torch.Tensor) -> torch.Tensor:
        """``F`` for every node: ``(..., 6)``, ``(..., N, D_h)`` -> ``(..., N + 1, embed_dim)``."""
        return torch.cat(
            [self.robot_embedding(robot_feats).unsqueeze(-2), self.human_embedding(human_feats)], -2
        )

    def step(
        self, robot_feats: torch.Tensor, human_feats: torch.Tensor, hidden: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """One control step of eq. 7-8.

        Args:
            robot_feats: ``(B, 6)`` robot features at time t.
            human_feats: ``(B, N, D_h)`` extended human features at time t.
            hidden: ``(B, N + 1, H)`` memory ``M^{t-1}``, or None at an episode's start (zeros).

        Returns:
            ``(M^t, hidden^t)``, both ``(B, N + 1, H)`` (the same tensor: the memory is the output);
            pass the second back in at the next step.
        """
        self._check(robot_feats, human_feats, window=False)
        window = self.forward_window(robot_feats.unsqueeze(1), human_feats.unsqueeze(1), hidden)
        return window[:, 0], window[:, 0]

    def forward_window(
        self, robot_feats: torch.Tensor, human_feats: torch.Tensor, hidden0: torch.Tensor | None = None
    ) -> torch.Tensor:
        """Eq. 7-8 over a history window.

        Args:
            robot_feats: ``(B, T, 6)`` robot features, oldest first.
            human_feats: ``(B, T, N, D_h)`` extended human features.
            hidden0: ``(B, N + 1, H)`` memory before the window, or None (zeros).

        Returns:
            ``(B, T, N + 1, H)`` memories ``M^t`` for every step of the window.
        """
        self._check(robot_feats, human_feats, window=True)
        batch, steps, humans = human_feats.shape[:3]
        nodes = self.embed(robot_feats, human_feats)  # (B, T, N + 1, E)
        # every node of every scene is one GRU sequence: (B * (N + 1), T, E)
        sequences = nodes.transpose(1, 2).reshape(batch * (humans + 1), steps, -1)
        if hidden0 is not None:
            expected = (batch, humans + 1, self.hidden_dim)
            if tuple(hidden0.shape) != expected:
                raise ValueError(f"hidden has shape {tuple(hidden0.shape)}; expected {expected}")
            hidden0 = hidden0.reshape(1, batch * (humans + 1), self.hidden_dim).contiguous()
        output, _ = self.gru(sequences, hidden0)
        return output.reshape(batch, humans + 1, steps, self.hidden_dim).transpose(1, 2)

    def forward(
        self, robot_feats: torch.Tensor, human_feats: torch.Tensor, hidden0: torch.Tensor | None = None
    ) -> torch.Tensor:
        """Alias of ``forward_window``."""
        return self.forward_window(robot_feats, human_feats, hidden0)

    def _check(self, robot_feats: torch.Tensor, human_feats: torch.Tensor, *, window: bool) -> None:
        lead = "B, T" if window else "B"
        rank = 3 if window else 2
        if robot_feats.ndim != rank or robot_feats.shape[-1] != self.robot_dim:
            raise ValueError(
                f"robot_feats has shape {tuple(robot_feats.shape)}; expected ({lead}, {self.robot_dim})"
            )
        if human_feats.ndim != rank + 1 or human_feats.shape[-1] != self.human_dim:
            raise ValueError(
                f"human_feats has shape {tuple(human_feats.shape)}; expected ({lead}, N, {self.human_dim})"
            )
        if tuple(human_feats.shape[: rank - 1]) != tuple(robot_feats.shape[: rank - 1]):
            raise ValueError(
                f"leading shapes differ: robot_feats {tuple(robot_feats.shape)}, "
                f"human_feats {tuple(human_feats.shape)}"
            )
