"""The elementwise and small dense math of the networks' numba kernels, each written once.

numba compiles ``math.exp`` to one scalar libm call per element; written as range reduction, a
polynomial and a power of two built from its exponent bits, the loops vectorise. Every kernel
(GRU, attention, GELU, the fused collection actor) takes exp, sigmoid, tanh, lerp, GELU and its
small vector-matrix products from here. The functions follow their arrays' dtype: float32 data
is computed in float32, float64 data in float64 (the gradient checks), through :func:`exp`,
which picks :func:`exp32` or :func:`exp64` at compile time; the other constants are exact in
both (1, 2, 0.5) or passed in the data's dtype (:func:`gelu_constants`).

The vector functions work in place (``exp``, ``sigmoid``) or on two arrays that must not
overlap (``tanh``): a loop over an output that aliases its input fails LLVM's runtime overlap
check and runs scalar, about 3x slower.

numba's on-disk cache (``cache=True``) keys a kernel on its own file only: after an edit here,
delete ``src/macmarl/networks/__pycache__/*.nb[ic]``, or the GRU, attention and actor kernels
keep running the code they were compiled with.

Accuracy, measured by ``tests/test_numerics.py`` against float64 (for float32) or long double
(for float64) references over the whole input range, edges included (the bounds below are what
it asserts, the measured maxima in parentheses):

* :func:`exp32` / :func:`exp64`: Cody-Waite reduction to ``|r| <= ln2 / 2``, then Cephes
  ``expf``'s degree-5 polynomial (float32) or Taylor degree 13 (float64), times ``2^k`` built
  from its exponent bits: <= 1.1 ulp (1.01 / 0.87) on [-87, 88] (float32) and [-708, 708]
  (float64), ties of ``k = round(x / ln 2)`` included. Arguments are clamped to that interval,
  so the result saturates at ``exp(88)`` (1.65e38) / ``exp(708)`` instead of +inf and at
  ``exp(-87)`` (1.6e-38) / ``exp(-708)`` instead of underflowing; NaN stays NaN.
* :func:`sigmoid` ``1 / (1 + exp(-x))``: <= 3 ulp (2.4 / 2.2) for x above the clamp's floor
  (-87 / -708); below it the result is the floor's ``1 / (1 + exp(88))`` (6e-39 in float32)
  instead of a smaller number (absolute error < 1e-37); +inf -> 1, NaN -> NaN.
* :func:`tanh`: ``sign(x) (1 - 2 / (exp(2|x|) + 1))`` for ``|x| >= 0.625`` (no cancellation
  there), a minimax odd polynomial (float32, Cephes ``tanhf``) or rational function (float64,
  Cephes ``tanh``) below, so the relative accuracy holds down to the smallest subnormal (the
  ``(1 - e) / (1 + e)`` form it replaced lost all of it below ~1e-9): <= 2 ulp (1.3 / 1.3);
  +-inf -> +-1, NaN -> NaN; ``tanh(-0)`` is +0.
* :func:`lerp` is ``torch.lerp``'s two-sided formula, branch for branch: bitwise equal to it in
  both precisions, exact at both ends.
* :func:`gelu_forward` / :func:`gelu_backward`: the tanh-approximated GELU written as
  ``x sigmoid(2 k0 (x + k1 x^3))`` (the same function as ``0.5 x (1 + tanh(...))``, without its
  cancellation at x < 0), and its derivative, with ``x`` clamped to +-10 inside the sigmoid's
  argument (where it is flat: no cube overflows, ``gelu(x) = x`` and slope 1 above, below
  1e-35 under). float32: within 2 ulp of ``x`` (1.55) of the exact function, the backward within
  ``4e-6 |d_y|`` (2e-6; torch's own float32 backward: 1e-6); float64: relative error below
  ``1e-15 (1 + |2 k0 (x + k1 x^3)|)`` (the rounding of the exponential's argument).
  ``gelu(-inf)`` is -inf (torch: NaN); NaN stays NaN.
* :func:`add_vec_mat` ``acc += x @ w``, and row by row through it :func:`add_matmul` / :func:`dense`
  (``out[:rows] (+)= [b +] x[:rows] @ w``): a fixed order (eight rows of ``w`` per pass, summed
  pairwise, with fused multiply-adds), the float rounding of a dot product, not bitwise equal to
  a GEMM, which sums in another order.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, types
from numba.extending import overload

F32 = np.float32
_JIT = {"cache": True, "error_model": "numpy", "fastmath": {"contract"}}

_LOG2E = 1.4426950408889634
_LN2_HI = 6.93147180369123816490e-01  # ln 2 split in two (Cody-Waite): k * _LN2_HI is exact for |k| < 2^11
_LN2_LO = 1.90821492927058770002e-10
_EXP_CLAMP = 708.0  # exp(+-708) and 2^+-1021 stay normal float64
_EXP_BIT = 1 << 52  # the lowest exponent bit of a float64
_LN2_HI32 = 0.693359375  # 2^-1 + 2^-6 + 2^-8 + 2^-9 + 2^-11: k * _LN2_HI32 is exact in float32 for |k| < 2^12
_LN2_LO32 = -2.12194440e-4
_TANH_SMALL = 0.625  # below: the polynomial / rational branch of tanh


@njit(**_JIT)
def exp32(y: np.ndarray, bits: np.ndarray) -> None:
    """``y <- exp(y)`` for a float32 vector; ``bits`` int32 work space at least as long. Cephes
    ``expf``; see the module docstring for its range."""
    n = y.shape[0]
    for i in range(n):
        v = min(max(y[i], F32(-87.0)), F32(88.0))
        k = np.floor(v * F32(_LOG2E) + F32(0.5))
        r = v - k * F32(_LN2_HI32) - k * F32(_LN2_LO32)
        p = F32(1.9875691500e-4)
        p = p * r + F32(1.3981999507e-3)
        p = p * r + F32(8.3334519073e-3)
        p = p * r + F32(4.1665795894e-2)
        p = p * r + F32(1.6666665459e-1)
        p = p * r + F32(5.0000001201e-1)
        y[i] = p * r * r + r + F32(1.0)
        bits[i] = (np.int32(k) + np.int32(127)) << np.int32(23)  # 2^k as float32 bits
    scale = bits[:n].view(np.float32)
    for i in range(n):
        y[i] *= scale[i]


@njit(**_JIT)
def exp64(y: np.ndarray, bits: np.ndarray) -> None:
    """``y <- exp(y)`` for a float64 vector; ``bits`` int64 work space at least as long.
    ``exp(v) = 2^k exp(r)``, ``k = round(v / ln 2)``, ``|r| <= ln2 / 2``."""
    n = y.shape[0]
    for j in range(n):
        v = min(max(y[j], -_EXP_CLAMP), _EXP_CLAMP)
        k = math.floor(v * _LOG2E + 0.5)
        bits[j] = (np.int64(k) + 1023) * _EXP_BIT
        r = (v - k * _LN2_HI) - k * _LN2_LO
        p = 1.6059043836821613e-10  # 1/13!
        p = p * r + 2.08767569878681e-09
        p = p * r + 2.505210838544172e-08
        p = p * r + 2.755731922398589e-07
        p = p * r + 2.7557319223985893e-06
        p = p * r + 2.48015873015873e-05
        p = p * r + 0.0001984126984126984
        p = p * r + 0.001388888888888889
        p = p * r + 0.008333333333333333
        p = p * r + 0.041666666666666664
        p = p * r + 0.16666666666666666
        p = p * r + 0.5
        p = p * r + 1.0
        y[j] = p * r + 1.0
    scale = bits[:n].view(np.float64)
    for j in range(n):
        y[j] *= scale[j]


def exp(y: np.ndarray, bits: np.ndarray) -> None:
    """``y <- exp(y)`` in ``y``'s dtype: :func:`exp32` (int32 ``bits``) or :func:`exp64` (int64)."""
    (exp32 if y.dtype == np.float32 else exp64)(y, bits)


@overload(exp, jit_options=_JIT)
def _exp_typed(y, bits):
    return (lambda y, bits: exp32(y, bits)) if y.dtype == types.float32 else (lambda y, bits: exp64(y, bits))


def work_bits(n: int, like: np.ndarray) -> np.ndarray:
    """The ``bits`` work space of :func:`exp` for ``n`` elements of ``like``'s dtype (int32 or int64)."""
    return np.empty(n, np.int32 if like.dtype == np.float32 else np.int64)


@overload(work_bits, jit_options=_JIT)
def _work_bits_typed(n, like):
    return (lambda n, like: np.empty(n, np.int32)) if like.dtype == types.float32 else \
        (lambda n, like: np.empty(n, np.int64))


@njit(**_JIT)
def sigmoid(y: np.ndarray, bits: np.ndarray) -> None:
    """``y <- 1 / (1 + exp(-y))``."""
    n = y.shape[0]
    for i in range(n):
        y[i] = -y[i]
    exp(y, bits)
    for i in range(n):
        y[i] = F32(1.0) / (F32(1.0) + y[i])


def _tanh_small(v):
    """tanh on ``|v| < 0.625`` in ``v``'s precision (float32 polynomial, float64 rational function)."""
    raise NotImplementedError("compiled only")


@overload(_tanh_small, jit_options=_JIT)
def _tanh_small_typed(v):
    if v == types.float32:
        def small32(v):  # Cephes tanhf
            z = v * v
            p = F32(-5.70498872745e-3)
            p = p * z + F32(2.06390887954e-2)
            p = p * z - F32(5.37397155531e-2)
            p = p * z + F32(1.33314422036e-1)
            p = p * z - F32(3.33332819422e-1)
            return v + v * z * p
        return small32

    def small64(v):  # Cephes tanh: x + x^3 P(x^2) / Q(x^2)
        z = v * v
        p = (-9.64399179425052238628e-1 * z - 9.92877231001918586564e1) * z - 1.61468768441708447952e3
        q = ((z + 1.12811678491632931402e2) * z + 2.23548839060100448583e3) * z + 4.84406305325125486048e3
        return v + v * z * (p / q)
    return small64


@njit(**_JIT)
def tanh(x: np.ndarray, out: np.ndarray, bits: np.ndarray) -> None:
    """``out = tanh(x)`` (``out`` must not overlap ``x``): see the module docstring for the two branches."""
    n = x.shape[0]
    for i in range(n):
        out[i] = F32(2.0) * abs(x[i])
    exp(out[:n], bits)
    for i in range(n):
        v = x[i]
        big = F32(1.0) - F32(2.0) / (out[i] + F32(1.0))
        big = big if v >= F32(0.0) else -big
        out[i] = _tanh_small(v) if abs(v) < F32(_TANH_SMALL) else big


@njit(**_JIT)
def lerp(start, end, weight):
    """``torch.lerp(start, end, weight)``, the same two-sided formula: exact at both ends."""
    d = end - start
    return start + weight * d if abs(weight) < F32(0.5) else end - d * (F32(1.0) - weight)


@njit(**_JIT)
def add_vec_mat(x: np.ndarray, w: np.ndarray, acc: np.ndarray) -> None:
    """``acc += x @ w`` for ``x [K]``, ``w [K, J]``: eight rows of ``w`` per pass over ``acc``, so that
    the accumulator is read and written once per eight multiply-adds (fixed order: pairwise per block)."""
    K = w.shape[0]
    K8 = K - K % 8
    for k in range(0, K8, 8):
        x0, x1, x2, x3, x4, x5, x6, x7 = x[k], x[k + 1], x[k + 2], x[k + 3], x[k + 4], x[k + 5], x[k + 6], x[k + 7]
        w0, w1, w2, w3, w4, w5, w6, w7 = w[k], w[k + 1], w[k + 2], w[k + 3], w[k + 4], w[k + 5], w[k + 6], w[k + 7]
        for j in range(acc.shape[0]):
            acc[j] += (((x0 * w0[j] + x1 * w1[j]) + (x2 * w2[j] + x3 * w3[j]))
                       + ((x4 * w4[j] + x5 * w5[j]) + (x6 * w6[j] + x7 * w7[j])))
    for k in range(K8, K):
        xk = x[k]
        wk = w[k]
        for j in range(acc.shape[0]):
            acc[j] += xk * wk[j]


@njit(**_JIT)
def add_matmul(x: np.ndarray, rows: int, w: np.ndarray, out: np.ndarray) -> None:
    """``out[r] += x[r] @ w`` for ``r < rows`` (``x [>= rows, K]``, ``w [K, J]``), row by row
    through :func:`add_vec_mat`."""
    for r in range(rows):
        add_vec_mat(x[r], w, out[r])


@njit(**_JIT)
def dense(x: np.ndarray, rows: int, w: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    """``out[r] = b + x[r] @ w`` for ``r < rows`` (the products of :func:`add_matmul`)."""
    for r in range(rows):
        o = out[r]
        for j in range(o.shape[0]):
            o[j] = b[j]
    add_matmul(x, rows, w, out)


_GELU_K0 = math.sqrt(2.0 / math.pi)
_GELU_K1 = 0.044715
_GELU_FLAT = 10.0  # |x| beyond: sigmoid(2 k0 (x + k1 x^3)) is 1 or below 1e-37 in both precisions
GELU_CHUNK = 512


def gelu_constants(dtype: np.dtype) -> np.ndarray:
    """The constants of :func:`gelu_forward` / :func:`gelu_backward` in ``dtype``."""
    return np.array([-2.0 * _GELU_K0, _GELU_K1, 2.0 * _GELU_K0, 3.0 * _GELU_K1, _GELU_FLAT], dtype)


@njit(**_JIT)
def gelu_forward(x: np.ndarray, y: np.ndarray, c: np.ndarray) -> None:
    """``y = 0.5 x (1 + tanh(k0 (x + k1 x^3)))`` as ``x * sigmoid(2 k0 (x + k1 x^3))``; flat arrays,
    chunk by chunk; ``c = gelu_constants(x.dtype)``. The sigmoid's argument is taken at ``x``
    clamped to +-10 (where it is flat), so no cube overflows."""
    c0, c1, cl = c[0], c[1], c[4]  # scalars: loads from an array that may alias the outputs would not vectorise
    buf = np.empty(GELU_CHUNK, x.dtype)
    bits = work_bits(GELU_CHUNK, x)
    n = x.shape[0]
    for s0 in range(0, n, GELU_CHUNK):
        m = min(GELU_CHUNK, n - s0)
        xs, ys, b = x[s0:s0 + m], y[s0:s0 + m], buf[:m]
        for j in range(m):
            u = min(max(xs[j], -cl), cl)
            b[j] = c0 * (u + c1 * u * u * u)
        exp(b, bits)
        for j in range(m):
            ys[j] = xs[j] / (F32(1.0) + b[j])


@njit(**_JIT)
def gelu_backward(x: np.ndarray, d_y: np.ndarray, d_x: np.ndarray, c: np.ndarray) -> None:
    """``d_x = d_y * d gelu(x) / dx`` for the form of :func:`gelu_forward` (``x`` clamped to +-10
    inside, where the derivative is 1 or below 1e-35); flat arrays."""
    c0, c1, c2, c3, cl = c[0], c[1], c[2], c[3], c[4]
    buf = np.empty(GELU_CHUNK, x.dtype)
    bits = work_bits(GELU_CHUNK, x)
    n = x.shape[0]
    for s0 in range(0, n, GELU_CHUNK):
        m = min(GELU_CHUNK, n - s0)
        xs, gs, ds, b = x[s0:s0 + m], d_y[s0:s0 + m], d_x[s0:s0 + m], buf[:m]
        for j in range(m):
            u = min(max(xs[j], -cl), cl)
            b[j] = c0 * (u + c1 * u * u * u)
        exp(b, bits)
        for j in range(m):
            u = min(max(xs[j], -cl), cl)
            sg = F32(1.0) / (F32(1.0) + b[j])
            ds[j] = gs[j] * (sg + u * sg * (F32(1.0) - sg) * c2 * (F32(1.0) + c3 * u * u))
