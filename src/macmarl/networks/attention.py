"""Aggregation of agent tokens: a one-layer, non-causal, pre-LayerNorm GPT-2 block (spec 3.4).

The "sequence" is the ``N`` agent tokens of one joint decision point; a learned position
table indexed by agent gives each token its identity. Written with plain ``torch.nn``.
"""

from __future__ import annotations

import math

import torch
from torch import nn
from torch.nn import functional as F


BROADCAST_MAX_TOKENS = 8


def attend(q: torch.Tensor, k: torch.Tensor, v: torch.Tensor, dropout: float) -> torch.Tensor:
    """``dropout(softmax(q k^T / sqrt(hd))) v`` for ``[rows, heads, N, hd]`` inputs.

    With a handful of agent tokens per row, broadcast products beat the batched matmuls
    inside ``scaled_dot_product_attention`` (~2x on CPU, forward and backward); longer
    token sequences go to it.
    """
    if q.shape[-2] > BROADCAST_MAX_TOKENS:
        return F.scaled_dot_product_attention(q, k, v, dropout_p=dropout)
    scores = (q.unsqueeze(3) * k.unsqueeze(2)).sum(-1) * (1.0 / math.sqrt(q.shape[-1]))  # [rows, heads, N, N]
    probs = F.dropout(torch.softmax(scores, dim=-1), dropout, training=dropout > 0)
    return (probs.unsqueeze(-1) * v.unsqueeze(2)).sum(3)


class AgentAttentionBlock(nn.Module):
    """``x = tok + pos; x += Attn(LN1 x); x += MLP(LN2 x); LN_f x``, dropout on embeddings,
    attention probabilities and both residual branches; GPT-2 initialisation."""

    def __init__(self, d: int, n_heads: int = 2, dropout: float = 0.1, n_positions: int = 1024,
                 n_agents: int | None = None):
        super().__init__()
        if d % n_heads:
            raise ValueError(f"attention width {d} is not divisible by n_heads={n_heads}")
        if n_agents is not None and n_agents > n_positions:
            raise ValueError(f"{n_agents} agents do not fit a position table of {n_positions} rows")
        self.d, self.n_heads, self.p = d, n_heads, dropout
        self.pos = nn.Embedding(n_positions, d)
        self.ln1 = nn.LayerNorm(d, eps=1e-5)
        self.qkv = nn.Linear(d, 3 * d)
        self.attn_proj = nn.Linear(d, d)
        self.ln2 = nn.LayerNorm(d, eps=1e-5)
        self.fc = nn.Linear(d, 4 * d)
        self.mlp_proj = nn.Linear(4 * d, d)
        self.ln_f = nn.LayerNorm(d, eps=1e-5)
        for lin in (self.qkv, self.fc):
            nn.init.normal_(lin.weight, 0.0, 0.02)
            nn.init.zeros_(lin.bias)
        for lin in (self.attn_proj, self.mlp_proj):
            nn.init.normal_(lin.weight, 0.0, 0.02 / math.sqrt(2.0))
            nn.init.zeros_(lin.bias)
        nn.init.normal_(self.pos.weight, 0.0, 0.02)

    def forward(self, tokens: torch.Tensor, dropout: bool) -> torch.Tensor:
        """``tokens [rows, N, d]`` -> ``[rows, N, d]``; ``dropout`` switches all dropouts."""
        R, N, d = tokens.shape
        p = self.p if dropout else 0.0
        x = F.dropout(tokens + self.pos.weight[:N], p, training=p > 0)
        h = self.ln1(x)
        q, k, v = self.qkv(h).split(d, dim=-1)
        hd = d // self.n_heads
        q, k, v = (t.reshape(R, N, self.n_heads, hd).transpose(1, 2) for t in (q, k, v))
        y = attend(q, k, v, p)
        y = y.transpose(1, 2).reshape(R, N, d)
        x = x + F.dropout(self.attn_proj(y), p, training=p > 0)
        h = F.gelu(self.fc(self.ln2(x)), approximate="tanh")
        x = x + F.dropout(self.mlp_proj(h), p, training=p > 0)
        return self.ln_f(x)
