"""Numba kernels of the critic's attention block on the CPU: dropout masks, the attention
core over a handful of agent tokens, and the tanh-approximated GELU; forward and backward.

Each replaces a chain of tensor ops whose intermediates (broadcast products, dropout noise,
GELU's polynomial) dominated the block's time. Arithmetic agrees with the tensor ops to
float rounding (fixed summation orders; ``exp`` and the GELU are those of
:mod:`macmarl.networks.numerics`, re-exported here as the block's kernels).

Dropout masks come from a counter-based generator (splitmix64 of ``seed + index``): one
vectorised pass fills every mask of a critic pass, keyed by one 62-bit seed the caller
draws from torch's generator, so runs stay reproducible from torch's RNG state.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from macmarl.networks.numerics import exp64, gelu_backward, gelu_constants, gelu_forward

__all__ = ["UNIFORM_BITS", "attention_backward", "attention_forward", "dropout_mask", "gelu_backward",
           "gelu_constants", "gelu_forward"]

# splitmix64 constants as signed int64 (numba's int64 arithmetic wraps like uint64)
_GOLDEN = 0x9E3779B97F4A7C15 - (1 << 64)
_MIX1 = 0xBF58476D1CE4E5B9 - (1 << 64)
_MIX2 = 0x94D049BB133111EB - (1 << 64)
_LOW34, _LOW37, _LOW33 = (1 << 34) - 1, (1 << 37) - 1, (1 << 33) - 1  # logical shifts of int64
UNIFORM_BITS = 24


@njit(cache=True, error_model="numpy")
def dropout_mask(out: np.ndarray, seed: int, threshold: int, scale: float) -> None:
    """``out[j] = scale`` where draw ``j`` (24 bits of the stream keyed by ``seed``) is ``>= threshold``, else 0.

    With ``threshold = round(p * 2^24)`` an entry is dropped with probability ``p`` (to 2^-24).
    """
    for j in range(out.shape[0]):
        z = seed + (j + 1) * _GOLDEN
        z = (z ^ ((z >> 30) & _LOW34)) * _MIX1
        z = (z ^ ((z >> 27) & _LOW37)) * _MIX2
        z = z ^ ((z >> 31) & _LOW33)
        out[j] = scale if ((z >> 40) & 0xFFFFFF) >= threshold else 0.0


@njit(cache=True, error_model="numpy", fastmath={"contract", "reassoc"})
def attention_forward(qkv: np.ndarray, mask: np.ndarray, heads: int, scale: float, masked: bool,
                      y: np.ndarray, probs: np.ndarray) -> None:
    """``qkv [R, N, 3d]`` (q | k | v, heads side by side in each) -> ``y [R, N, d]`` and ``probs [R, heads, N, N]``.

    ``y = dropout(softmax(q k^T * scale)) v`` per row and head; ``mask`` (same shape as
    ``probs``, 0 or ``1 / (1 - p)``) multiplies the probabilities when ``masked``. The dot
    products are summed in vector lanes (``reassoc``): a fixed order, not the sequential one.
    """
    R, N, D3 = qkv.shape
    d = D3 // 3
    hd = d // heads
    s = np.empty(N, np.float64)
    bits = np.empty(N, np.int64)
    for r in range(R):
        t = qkv[r]
        yr = y[r]
        for hh in range(heads):
            c = hh * hd
            for a in range(N):
                q = t[a, c:c + hd]
                top = -np.inf
                for b in range(N):
                    k = t[b, d + c:d + c + hd]
                    acc = 0.0
                    for l in range(hd):
                        acc += np.float64(q[l]) * np.float64(k[l])
                    s[b] = acc * scale
                    top = max(top, s[b])
                for b in range(N):
                    s[b] -= top
                exp64(s, bits)
                tot = 0.0
                for b in range(N):
                    tot += s[b]
                out = yr[a, c:c + hd]
                out[:] = 0.0
                for b in range(N):
                    probs[r, hh, a, b] = s[b] / tot
                    pd = probs[r, hh, a, b] * mask[r, hh, a, b] if masked else probs[r, hh, a, b]
                    v = t[b, 2 * d + c:2 * d + c + hd]
                    for l in range(hd):
                        out[l] += pd * v[l]


@njit(cache=True, error_model="numpy", fastmath={"contract", "reassoc"})
def attention_backward(d_y: np.ndarray, qkv: np.ndarray, probs: np.ndarray, mask: np.ndarray, heads: int,
                       scale: float, masked: bool, d_qkv: np.ndarray) -> None:
    """Gradient of :func:`attention_forward` w.r.t. ``qkv``, accumulated into ``d_qkv`` (zeroed by the caller)."""
    R, N, D3 = qkv.shape
    d = D3 // 3
    hd = d // heads
    dp = np.empty(N, np.float64)
    for r in range(R):
        t = qkv[r]
        g = d_y[r]
        dt = d_qkv[r]
        for hh in range(heads):
            c = hh * hd
            for a in range(N):
                ga = g[a, c:c + hd]
                dot = 0.0
                for b in range(N):
                    v = t[b, 2 * d + c:2 * d + c + hd]
                    acc = 0.0
                    for l in range(hd):
                        acc += np.float64(ga[l]) * np.float64(v[l])
                    m = mask[r, hh, a, b] if masked else 1.0
                    pd = probs[r, hh, a, b] * m
                    dv = dt[b, 2 * d + c:2 * d + c + hd]
                    for l in range(hd):
                        dv[l] += pd * ga[l]
                    dp[b] = acc * m  # d loss / d probs
                    dot += probs[r, hh, a, b] * dp[b]
                q = t[a, c:c + hd]
                dq = dt[a, c:c + hd]
                for b in range(N):
                    ds = probs[r, hh, a, b] * (dp[b] - dot) * scale
                    k = t[b, d + c:d + c + hd]
                    dk = dt[b, d + c:d + c + hd]
                    for l in range(hd):
                        dq[l] += ds * k[l]
                        dk[l] += ds * q[l]
