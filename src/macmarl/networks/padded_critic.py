"""Padded joint critics (spec 6): an MLP+GRU over the concatenated held observations of all agents.

The input at every joint decision point ``l_k`` is the *padded view* of the buffer
(``Batch.point_obs``: each agent's held macro-observation there, concatenated over agents);
the GRU advances once per joint decision point for all agents together:
``FC(c0) LReLU FC(c0) LReLU GRU(c_rnn) FC(c1) LReLU FC(1)``.

* ``n_critics = 1``: Mac-NIACC's centralized critic (and MAPPO's, whose output layer is a
  PopArt head when ``use_popart``); ``forward`` returns ``[E, P]``.
* ``n_critics = N``: Mac-IAICC's one critic per agent, all evaluated by one stacked call;
  ``forward`` returns ``[N, E, P]``.

Same interface as :class:`~macmarl.networks.critic.AgentCentricCritic`: ``prepare(batch)``,
``forward(inputs, dropout)`` (values at ``l_0..l_K``, 0 on padding) and ``popart``.
There is no dropout in these networks; the argument is accepted for the interface.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from macmarl.buffer import Batch
from macmarl.networks.gru_sequence import Packing
from macmarl.networks.popart import PopArt
from macmarl.networks.stacked import LEAKY_GAIN, StackedEncoder, StackedLinear


@dataclass
class PaddedInputs:
    joint: torch.Tensor  # [C, E * P, N * D] the padded joint view, one row per point (a broadcast over critics)
    packing: Packing  # sequence e: the points l_0..l_K of episode e
    valid: torch.Tensor  # [E, P] bool


class PaddedJointCritic(nn.Module):
    """``n_critics`` stacked padded joint critics over ``n_agents`` agents' observations."""

    def __init__(self, n_critics: int, n_agents: int, obs_dim: int, mlp: tuple[int, int], rnn: int,
                 use_popart: bool = False, popart_beta: float = 0.99999):
        super().__init__()
        if n_critics < 1:
            raise ValueError(f"n_critics must be >= 1, got {n_critics}")
        if use_popart and n_critics > 1:
            raise ValueError("PopArt keeps one set of value statistics: it needs n_critics=1, "
                             f"got n_critics={n_critics} with use_popart=true")
        c0, c1 = int(mlp[0]), int(mlp[1])
        self.n_critics, self.n_agents = n_critics, n_agents
        self.encoder = StackedEncoder(n_critics, n_agents * obs_dim, c0, rnn)
        self.fc3 = StackedLinear(n_critics, rnn, c1, LEAKY_GAIN)
        # The output layer is the PopArt layer (a plain linear map when disabled), so that the
        # PPO learner's normalise/denormalise calls work unchanged; per-agent critics (no
        # PopArt) use a stacked output layer instead.
        self.popart = PopArt(c1, popart_beta, enabled=use_popart)
        if n_critics == 1 and not use_popart:
            nn.init.xavier_uniform_(self.popart.linear.weight, gain=1.0)
            nn.init.zeros_(self.popart.linear.bias)
        self.out = StackedLinear(n_critics, c1, 1, 1.0) if n_critics > 1 else None

    def prepare(self, batch: Batch) -> PaddedInputs:
        """The joint observation at every point, one sequence per episode up to its last valid point."""
        obs = batch.point_obs  # [E, P, N, D]: the padded view
        E, P, N, D = obs.shape
        if N != self.n_agents:
            raise ValueError(f"critic built for {self.n_agents} agents got observations of {N}")
        joint = obs.reshape(1, E * P, N * D).expand(self.n_critics, -1, -1)
        length = batch.point_valid.sum(dim=1).cpu().numpy().astype(np.int64)
        packing = Packing.padded(self.n_critics, E, P)
        packing.length[:] = length[None]
        return PaddedInputs(joint, packing, batch.point_valid)

    def forward(self, inputs: PaddedInputs, dropout: bool = False) -> torch.Tensor:
        valid = inputs.valid
        E, P = valid.shape
        y = self.encoder.unroll(inputs.joint, inputs.packing)  # [C, E * P, H]
        y = torch.nn.functional.leaky_relu(self.fc3(y))
        if self.out is None:
            with torch.autocast(y.device.type, enabled=False):  # the value head stays float32 under bf16
                values = self.popart(y.to(self.popart.linear.weight.dtype)).reshape(E, P)
        else:
            values = self.out(y).to(self.fc3.weight.dtype).reshape(self.n_critics, E, P)
        return values * valid.to(values.dtype)
