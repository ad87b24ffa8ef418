"""The agent-centric critic (spec 3.3-3.4): per-agent encoders over each agent's own
macro-observations, "last available" gathering to the joint decision points, attention
over agent tokens, mean-pooled PopArt value head.

Critics share one interface so the learner can swap them by config:
``prepare(batch) -> inputs`` (the gathering, packing and index work that no parameter
touches, done once per update and shared by the online and target critics) and
``forward(inputs, dropout) -> normalised values [E, P]`` at every decision point
``l_0..l_K`` (0 on padding); ``critic.popart`` holds the value statistics.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from macmarl.buffer import Batch
from macmarl.networks.attention import AgentAttentionBlock
from macmarl.networks.gru_sequence import Packing
from macmarl.networks.popart import PopArt
from macmarl.networks.stacked import LEAKY_GAIN, StackedEncoder
from macmarl.networks.time_embedding import SinusoidalTimeEmbedding

VALUE_HEADS = ("mean_linear", "max_linear")


@dataclass
class CriticInputs:
    """A batch as the agent-centric critic reads it, built once per update (no parameters involved)."""

    x: torch.Tensor  # [N, S, d_in] each agent's encoder inputs (observation + time embedding), packed
    packing: Packing  # agent i's sequence e: its selected points of episode e
    tokens: torch.Tensor  # [R * N] row of the flattened [N * S] encoder outputs holding agent i's latest step at point r
    points: torch.Tensor  # [R] flat index in [E * P] of the R valid points
    shape: tuple[int, int]  # (E, P)


def encoder_selection(start: torch.Tensor, valid: torch.Tensor, duplicate: bool = False) -> torch.Tensor:
    """``[N, E, P]``: the points where each agent's encoder steps, i.e. where it has a new
    macro-observation (every valid point if ``duplicate``); every agent starts at ``l_0``."""
    sel = valid[:, :, None].expand_as(start).clone() if duplicate else (start & valid[:, :, None])
    sel[:, 0] = valid[:, 0, None]
    return sel.permute(2, 0, 1)


class AgentCentricCritic(nn.Module):
    """One critic: ``N`` stacked encoders + aggregator (attention or MLP) + value head."""

    def __init__(self, n_agents: int, obs_dim: int, mlp: tuple[int, int], rnn: int, max_len: int,
                 time_emb: bool = True, time_emb_dim: int = 2, use_attention: bool = True, n_heads: int = 2,
                 dropout: float = 0.1, n_positions: int = 1024, value_head: str = "mean_linear",
                 use_popart: bool = True, popart_beta: float = 0.99999, duplicate: bool = False):
        super().__init__()
        if value_head not in VALUE_HEADS:
            raise ValueError(f"value_head must be one of {VALUE_HEADS}, got {value_head!r}")
        self.n_agents, self.hidden, self.duplicate, self.value_head = n_agents, rnn, duplicate, value_head
        self.time_emb = SinusoidalTimeEmbedding(max_len, time_emb_dim) if time_emb else None
        d_in = obs_dim + (time_emb_dim if time_emb else 0)
        self.encoder = StackedEncoder(n_agents, d_in, int(mlp[0]), rnn)
        if use_attention:
            self.attention = AgentAttentionBlock(rnn, n_heads, dropout, n_positions, n_agents)
            self.mix = None
            head_in = rnn
        else:
            self.attention = None
            self.mix = nn.Linear(n_agents * rnn, int(mlp[1]))
            nn.init.xavier_uniform_(self.mix.weight, gain=LEAKY_GAIN)
            nn.init.zeros_(self.mix.bias)
            head_in = int(mlp[1])
        self.popart = PopArt(head_in, popart_beta, enabled=use_popart)

    def prepare(self, batch: Batch) -> CriticInputs:
        """Gather and pack every agent's encoder inputs and the token indices (once per update)."""
        valid = batch.point_valid
        sel = encoder_selection(batch.point_start, valid, self.duplicate)  # [N, E, P]
        packing, flat = Packing.of_mask(sel)
        i, e, k = sel.nonzero(as_tuple=True)
        x = batch.point_obs[e, k, i]
        if self.time_emb is not None:
            x = torch.cat([x, self.time_emb(batch.point_time[e, k])], dim=-1)
        N, E, P = sel.shape
        packed = x.new_zeros(N * packing.rows, x.shape[-1])
        packed[flat] = x
        # agent i's latest encoder step at or before each point: its row start + (count so far - 1)
        length = sel.sum(dim=2)
        start = torch.cumsum(length, dim=1) - length
        agent = torch.arange(N, device=sel.device)[:, None, None]
        latest = agent * packing.rows + start[..., None] + torch.cumsum(sel, dim=2) - 1  # [N, E, P]
        tokens = latest.permute(1, 2, 0)[valid].reshape(-1)
        points = valid.reshape(-1).nonzero().squeeze(1)
        return CriticInputs(packed.view(N, packing.rows, -1), packing, tokens, points, (E, P))

    def forward(self, inputs: CriticInputs, dropout: bool) -> torch.Tensor:
        """Normalised values ``[E, P]`` at every decision point (0 on padding)."""
        y = self.encoder.unroll(inputs.x, inputs.packing)  # [N, S, H]
        N = y.shape[0]
        tokens = y.reshape(-1, self.hidden)[inputs.tokens].view(-1, N, self.hidden)  # [R, N, H] real points only
        if self.attention is not None:
            out = self.attention(tokens, dropout)
            pooled = out.mean(dim=1) if self.value_head == "mean_linear" else out.max(dim=1).values
        else:
            pooled = torch.nn.functional.leaky_relu(self.mix(tokens.reshape(tokens.shape[0], -1)))
        E, P = inputs.shape
        with torch.autocast(pooled.device.type, enabled=False):  # the value head stays float32 under bf16
            values = self.popart(pooled.to(self.popart.linear.weight.dtype))
        return values.new_zeros(E * P).index_copy(0, inputs.points, values).view(E, P)
