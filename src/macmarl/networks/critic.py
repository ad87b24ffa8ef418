"""The agent-centric critic (spec 3.3-3.4): per-agent encoders over each agent's own
macro-observations, "last available" gathering to the joint decision points, attention
over agent tokens, mean-pooled PopArt value head.

Critics share one interface so the learner can swap them by config:
``prepare(batch) -> context`` (index work done once per iteration) and
``forward(batch, context, dropout) -> normalised values [E, P]`` at every decision point
``l_0..l_K`` (0 on padding); ``critic.popart`` holds the value statistics.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from macmarl.buffer import Batch
from macmarl.networks.attention import AgentAttentionBlock
from macmarl.networks.popart import PopArt
from macmarl.networks.stacked import LEAKY_GAIN, StackedEncoder
from macmarl.networks.time_embedding import SinusoidalTimeEmbedding

VALUE_HEADS = ("mean_linear", "max_linear")


@dataclass
class EncoderIndex:
    """Where each agent's encoder steps: packed positions of its selected points and the gather back."""

    agent: torch.Tensor  # [S] agent index of each selected (e, k, i)
    episode: torch.Tensor  # [S]
    point: torch.Tensor  # [S]
    rank: torch.Tensor  # [S] position in the agent's packed sequence
    gather: torch.Tensor  # [N, E, P] packed position of the latest selected point at or before k
    length: int  # longest packed sequence


def encoder_index(start: torch.Tensor, valid: torch.Tensor, duplicate: bool = False) -> EncoderIndex:
    """Packing of the points where each agent has a new macro-observation (every valid point if ``duplicate``)."""
    sel = valid[:, :, None].expand_as(start).clone() if duplicate else (start & valid[:, :, None])
    sel[:, 0] = valid[:, 0, None]  # every agent starts at l_0
    count = sel.long().cumsum(dim=1)  # [E, P, N]
    e, k, i = sel.nonzero(as_tuple=True)
    rank = count[e, k, i] - 1
    gather = (count - 1).clamp(min=0).permute(2, 0, 1).contiguous()
    return EncoderIndex(i, e, k, rank, gather, int(count[:, -1].max()) if count.numel() else 1)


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

    def prepare(self, batch: Batch) -> EncoderIndex:
        return encoder_index(batch.point_start, batch.point_valid, self.duplicate)

    def forward(self, batch: Batch, index: EncoderIndex, dropout: bool) -> torch.Tensor:
        obs = batch.point_obs  # [E, P, N, D]
        E, P, N, _ = obs.shape
        x = obs[index.episode, index.point, index.agent]
        if self.time_emb is not None:
            x = torch.cat([x, self.time_emb(batch.point_time[index.episode, index.point])], dim=-1)
        packed = x.new_zeros(N, E, index.length, x.shape[-1])
        packed[index.agent, index.episode, index.rank] = x
        y = self.encoder.unroll(packed)  # [N, E, C, H]
        feats = torch.gather(y, 2, index.gather[..., None].expand(-1, -1, -1, self.hidden))  # [N, E, P, H]
        valid = batch.point_valid
        tokens = feats.permute(1, 2, 0, 3)[valid]  # [R, N, H] real points only
        if self.attention is not None:
            out = self.attention(tokens, dropout)
            pooled = out.mean(dim=1) if self.value_head == "mean_linear" else out.max(dim=1).values
        else:
            pooled = torch.nn.functional.leaky_relu(self.mix(tokens.reshape(tokens.shape[0], -1)))
        values = torch.zeros(E, P, dtype=pooled.dtype, device=pooled.device)
        values[valid] = self.popart(pooled)
        return values
