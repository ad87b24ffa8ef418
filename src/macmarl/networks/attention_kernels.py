"""Numba kernels of the critic's attention block on the CPU: dropout masks, the attention
core over a handful of agent tokens, and the tanh-approximated GELU; forward and backward.

Each replaces a chain of tensor ops whose intermediates (broadcast products, dropout noise,
GELU's polynomial) dominated the block's time. Arithmetic agrees with the tensor ops to
float rounding (fixed summation orders; ``exp`` from :mod:`macmarl.networks.vmath` or libm).

Dropout masks come from a counter-based generator (splitmix64 of ``seed + index``): one
vectorised pass fills every mask of a critic pass, keyed by one 62-bit seed the caller
draws from torch's generator, so runs stay reproducible from torch's RNG state.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from macmarl.networks.vmath import exp32_inplace, exp_inplace

# splitmix64 constants as signed int64 (numba's int64 arithmetic wraps like uint64)
_GOLDEN = 0x9E3779B97F4A7C15 - (1 << 64)
_MIX1 = 0xBF58476D1CE4E5B9 - (1 << 64)
_MIX2 = 0x94D049BB133111EB - (1 << 64)
_LOW34, _LOW37, _LOW33 = (1 << 34) - 1, (1 << 37) - 1, (1 << 33) - 1  # logical shifts of int64
UNIFORM_BITS = 24
_GELU_K0 = math.sqrt(2.0 / math.pi)
_GELU_K1 = 0.044715
_CHUNK = 512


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
                tot = 0.0
                for b in range(N):
                    s[b] = math.exp(s[b] - top)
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


def exp_workspace(dtype: np.dtype) -> tuple:
    """``(exp, buf, bits, scale, consts)`` for the GELU kernels: the vectorised ``exp`` of ``dtype``,
    its work space and the GELU constants in ``dtype`` (so that float32 data is computed in float32)."""
    consts = np.array([-2.0 * _GELU_K0, _GELU_K1, 2.0 * _GELU_K0, 3.0 * _GELU_K1, 1.0], dtype)
    if np.dtype(dtype) == np.float64:
        bits = np.empty(_CHUNK, np.int64)
        return exp_inplace, np.empty(_CHUNK, np.float64), bits, bits.view(np.float64), consts
    bits = np.empty(_CHUNK, np.int32)
    return exp32_inplace, np.empty(_CHUNK, np.float32), bits, bits.view(np.float32), consts


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def gelu_forward(x: np.ndarray, y: np.ndarray, exp, buf: np.ndarray, bits: np.ndarray, scale: np.ndarray,
                 c: np.ndarray) -> None:
    """``y = 0.5 x (1 + tanh(k0 (x + k1 x^3)))``, computed as ``x * sigmoid(2 k0 (x + k1 x^3))``; flat
    arrays, chunk by chunk through ``exp`` and its work space (:func:`exp_workspace`)."""
    c0, c1, one = c[0], c[1], c[4]  # scalars: loads from an array that may alias the outputs would not vectorise
    n = x.shape[0]
    for s0 in range(0, n, _CHUNK):
        m = min(_CHUNK, n - s0)
        xs, ys, b = x[s0:s0 + m], y[s0:s0 + m], buf[:m]
        for j in range(m):
            u = xs[j]
            b[j] = c0 * (u + c1 * u * u * u)
        exp(b, bits, scale)
        for j in range(m):
            ys[j] = xs[j] / (one + b[j])


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def gelu_backward(x: np.ndarray, d_y: np.ndarray, d_x: np.ndarray, exp, buf: np.ndarray, bits: np.ndarray,
                  scale: np.ndarray, c: np.ndarray) -> None:
    """``d_x = d_y * d gelu(x) / dx`` for the form of :func:`gelu_forward`; flat arrays."""
    c0, c1, c2, c3, one = c[0], c[1], c[2], c[3], c[4]
    n = x.shape[0]
    for s0 in range(0, n, _CHUNK):
        m = min(_CHUNK, n - s0)
        xs, gs, ds, b = x[s0:s0 + m], d_y[s0:s0 + m], d_x[s0:s0 + m], buf[:m]
        for j in range(m):
            u = xs[j]
            b[j] = c0 * (u + c1 * u * u * u)
        exp(b, bits, scale)
        for j in range(m):
            u = xs[j]
            sg = one / (one + b[j])
            ds[j] = gs[j] * (sg + u * sg * (one - sg) * c2 * (one + c3 * u * u))
