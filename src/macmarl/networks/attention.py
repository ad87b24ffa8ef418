"""Aggregation of agent tokens: a one-layer, non-causal, pre-LayerNorm GPT-2 block (spec 3.4).

The "sequence" is the ``N`` agent tokens of one joint decision point; a learned position
table indexed by agent gives each token its identity. The linear maps and LayerNorms are
plain ``torch.nn``; on the CPU the attention core, the tanh-GELU and the dropout masks are
numba kernels with hand-written backward passes (:mod:`macmarl.networks.attention_kernels`),
elsewhere the same arithmetic runs as tensor ops. Both compute the attention core in float32
(float64 stays float64) under bf16 autocast too, on every device. All dropout masks of a pass are drawn at
once (:func:`dropout_masks`).
"""

from __future__ import annotations

import math

import numpy as np
import torch
from torch import nn
from torch.autograd.function import once_differentiable
from torch.nn import functional as F

from macmarl.networks import attention_kernels as K
from macmarl.networks.kernel_arrays import as_dtype, compute_dtype, kernel_array, torch_dtype, uses_kernels


def attend(q: torch.Tensor, k: torch.Tensor, v: torch.Tensor, mask: torch.Tensor | None) -> torch.Tensor:
    """``(softmax(q k^T / sqrt(hd)) * mask) v`` for ``[rows, heads, N, hd]`` inputs as tensor ops
    (``mask [rows, heads, N, N]``: 0 or ``1 / (1 - p)``, or None); the reference of :class:`AttentionCore`."""
    scores = torch.matmul(q, k.transpose(-1, -2)) * (1.0 / math.sqrt(q.shape[-1]))  # [rows, heads, N, N]
    probs = torch.softmax(scores, dim=-1)
    if mask is not None:
        probs = probs * mask
    return torch.matmul(probs, v)


class AttentionCore(torch.autograd.Function):
    """``apply(qkv [R * N, 3d], mask [R, heads, N, N] | None, heads, N) -> y [R * N, d]`` (CPU kernels)."""

    @staticmethod
    def forward(ctx, qkv: torch.Tensor, mask: torch.Tensor | None, heads: int, n_tokens: int) -> torch.Tensor:
        RN, D3 = qkv.shape
        x = kernel_array(qkv).reshape(RN // n_tokens, n_tokens, D3)
        hd = D3 // 3 // heads
        m = kernel_array(mask, torch_dtype(x)) if mask is not None else np.zeros((1, 1, 1, 1), x.dtype)
        y = np.empty((RN, D3 // 3), x.dtype)
        probs = np.empty((RN // n_tokens, heads, n_tokens, n_tokens), x.dtype)
        K.attention_forward(x, m, heads, 1.0 / math.sqrt(hd), mask is not None, y.reshape(x.shape[0], n_tokens, -1),
                            probs)
        if ctx is not None:
            ctx.heads, ctx.masked, ctx.dtype = heads, mask is not None, qkv.dtype
            ctx.arrays = (x, probs, m)
        return torch.from_numpy(y)

    @staticmethod
    @once_differentiable
    def backward(ctx, d_y: torch.Tensor):
        x, probs, m = ctx.arrays
        R, N, D3 = x.shape
        hd = D3 // 3 // ctx.heads
        d_x = np.zeros_like(x)
        K.attention_backward(kernel_array(d_y, torch_dtype(x)).reshape(R, N, -1), x, probs, m, ctx.heads,
                             1.0 / math.sqrt(hd), ctx.masked, d_x)
        return as_dtype(torch.from_numpy(d_x.reshape(R * N, D3)), ctx.dtype), None, None, None


class GeluTanh(torch.autograd.Function):
    """``F.gelu(x, approximate="tanh")`` with CPU kernels for both passes (float32 and float64)."""

    @staticmethod
    def forward(ctx, x: torch.Tensor) -> torch.Tensor:
        a = kernel_array(x)
        y = np.empty_like(a)
        K.gelu_forward(a.reshape(-1), y.reshape(-1), K.gelu_constants(a.dtype))
        if ctx is not None:
            ctx.dtype, ctx.x = x.dtype, a
        return as_dtype(torch.from_numpy(y), x.dtype)

    @staticmethod
    @once_differentiable
    def backward(ctx, d_y: torch.Tensor):
        a = ctx.x
        d_x = np.empty_like(a)
        K.gelu_backward(a.reshape(-1), kernel_array(d_y, torch_dtype(a)).reshape(-1), d_x.reshape(-1),
                        K.gelu_constants(a.dtype))
        return as_dtype(torch.from_numpy(d_x), ctx.dtype)


def gelu_tanh(x: torch.Tensor) -> torch.Tensor:
    """tanh-GELU: the kernels for float CPU tensors; torch's own for bf16 (autocast: no conversion
    passes) and on other devices."""
    if not uses_kernels(x.device) or x.dtype == torch.bfloat16:
        return F.gelu(x, approximate="tanh")
    if torch.is_grad_enabled() and x.requires_grad:
        return GeluTanh.apply(x)
    return GeluTanh.forward(None, x)


def attention_core(qkv: torch.Tensor, mask: torch.Tensor | None, heads: int, n_tokens: int) -> torch.Tensor:
    """``qkv [R * N, 3d]`` (``N = n_tokens`` per row) -> ``[R * N, d]``: per row and head
    ``(softmax(q k^T / sqrt(hd)) * mask) v``."""
    if not uses_kernels(qkv.device):
        RN, D3 = qkv.shape
        R, d = RN // n_tokens, D3 // 3
        with torch.autocast(qkv.device.type, enabled=False):  # float32 under bf16, as the kernels
            qkv = qkv.to(compute_dtype(qkv.dtype))
            q, k, v = (t.reshape(R, n_tokens, heads, d // heads).transpose(1, 2) for t in qkv.split(d, dim=-1))
            return attend(q, k, v, mask).transpose(1, 2).reshape(RN, d)
    if torch.is_grad_enabled() and qkv.requires_grad:
        return AttentionCore.apply(qkv, mask, heads, n_tokens)
    return AttentionCore.forward(None, qkv, mask, heads, n_tokens)


def dropout_masks(p: float, shapes: list[tuple[int, ...]], device: torch.device) -> list[torch.Tensor]:
    """Inverted-dropout masks (0 with probability ``p``, else ``1 / (1 - p)``) of the given shapes,
    all drawn in one pass: on the CPU by :func:`attention_kernels.dropout_mask` keyed by one seed
    from torch's generator, elsewhere by ``torch.rand``."""
    sizes = [math.prod(s) for s in shapes]
    scale = 1.0 / (1.0 - p)
    if uses_kernels(device):
        arr = np.empty(sum(sizes), np.float32)
        seed = int(torch.randint(0, 1 << 62, (1,), device="cpu"))
        K.dropout_mask(arr, seed, round(p * (1 << K.UNIFORM_BITS)), scale)
        buf = torch.from_numpy(arr)
    else:
        buf = torch.rand(sum(sizes), device=device).ge_(p).mul_(scale)
    return [m.view(s) for m, s in zip(buf.split(sizes), shapes)]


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
        x = (tokens + self.pos.weight[:N]).view(R * N, d)  # 2-D from here: linear maps without reshapes
        m_emb = m_probs = m_attn = m_mlp = None
        if dropout and self.p > 0:
            m_emb, m_probs, m_attn, m_mlp = dropout_masks(
                self.p, [(R * N, d), (R, self.n_heads, N, N), (R * N, d), (R * N, d)], tokens.device)
            x = x * m_emb
        y = attention_core(self.qkv(self.ln1(x)), m_probs, self.n_heads, N)
        a = self.attn_proj(y)
        x = x + (a * m_attn if m_attn is not None else a)
        m = self.mlp_proj(gelu_tanh(self.fc(self.ln2(x))))
        x = x + (m * m_mlp if m_mlp is not None else m)
        return self.ln_f(x).view(R, N, d)
