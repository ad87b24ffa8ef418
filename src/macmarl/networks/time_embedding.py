"""Frozen sinusoidal embedding of the 1-based micro-step at which an observation arrived."""

from __future__ import annotations

import math

import torch
from torch import nn


class SinusoidalTimeEmbedding(nn.Module):
    """Table ``PE[p, 2j] = sin(p / 10000^(2j/D))``, ``PE[p, 2j+1] = cos(...)`` with ``max_len + 5`` rows.

    Index 0 is padding; real indices are ``t + 1``. With ``dim = 2`` this is ``[sin p, cos p]``.
    """

    def __init__(self, max_len: int, dim: int):
        super().__init__()
        if dim < 1 or max_len < 1:
            raise ValueError(f"time embedding needs dim >= 1 and max_len >= 1, got dim={dim}, max_len={max_len}")
        rows = max_len + 5
        pos = torch.arange(rows, dtype=torch.float64)[:, None]
        j = torch.arange(0, dim, 2, dtype=torch.float64)
        freq = torch.exp(-j * math.log(10000.0) / dim)
        table = torch.zeros(rows, dim, dtype=torch.float64)
        table[:, 0::2] = torch.sin(pos * freq)
        table[:, 1::2] = torch.cos(pos * freq)[:, : dim // 2]
        self.register_buffer("table", table.float(), persistent=False)
        self.dim = dim

    def forward(self, index: torch.Tensor, checked: bool = True) -> torch.Tensor:
        """Rows of ``index``; ``checked=False`` skips the range check (hot path, caller guarantees it)."""
        if checked and index.numel() and int(index.max()) >= self.table.shape[0]:
            raise ValueError(f"time index {int(index.max())} exceeds the embedding table ({self.table.shape[0]} rows)")
        return self.table[index]
