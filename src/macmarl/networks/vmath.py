"""Vectorisable elementwise math for the numba kernels of the networks (no libm call per element).

numba compiles ``math.exp`` to one scalar libm call per element (~8 ns here); written as
range reduction, a polynomial and an exponent built from bits, the loops vectorise.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_LOG2E = 1.4426950408889634
_LN2_HI = 6.93147180369123816490e-01  # ln 2 split in two (Cody-Waite): k * _LN2_HI is exact for |k| < 2^11
_LN2_LO = 1.90821492927058770002e-10
_EXP_CLAMP = 708.0  # exp(+-708) and 2^+-1021 stay normal float64
_EXP_BIT = 1 << 52  # the lowest exponent bit of a float64


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def exp_inplace(y: np.ndarray, bits: np.ndarray, scale: np.ndarray) -> None:
    """``y <- exp(y)`` for a float64 vector (relative error < 1e-14; arguments clamped to +-708);
    ``bits`` (int64, at least as long) and ``scale`` (its float64 view) are work space.

    ``exp(v) = 2^k exp(r)``, ``k = round(v / ln 2)``, ``|r| <= ln2 / 2``; the power of two is built
    from its exponent bits so that both loops vectorise (no libm call per element).
    """
    for j in range(y.shape[0]):
        v = min(max(y[j], -_EXP_CLAMP), _EXP_CLAMP)
        k = math.floor(v * _LOG2E + 0.5)
        bits[j] = (np.int64(k) + 1023) * _EXP_BIT
        r = (v - k * _LN2_HI) - k * _LN2_LO
        p = 2.505210838544172e-08  # 1/11!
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
    for j in range(y.shape[0]):
        y[j] *= scale[j]


_LN2_HI32 = 0.693359375  # 2^-1 + 2^-6 + 2^-8 + 2^-9 + 2^-11: k * _LN2_HI32 is exact in float32 for |k| < 2^12
_LN2_LO32 = -2.12194440e-4
_EXP_CLAMP32 = 87.0


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def exp32_inplace(y: np.ndarray, bits: np.ndarray, scale: np.ndarray) -> None:
    """``y <- exp(y)`` for a float32 vector (Taylor degree 7 after the same range reduction,
    within 2 ulp; arguments clamped to +-87); ``bits`` int32 work space, ``scale`` its float32 view."""
    for j in range(y.shape[0]):
        v = min(max(y[j], np.float32(-_EXP_CLAMP32)), np.float32(_EXP_CLAMP32))
        k = np.floor(v * np.float32(_LOG2E) + np.float32(0.5))
        bits[j] = (np.int32(k) + np.int32(127)) << np.int32(23)
        r = (v - k * np.float32(_LN2_HI32)) - k * np.float32(_LN2_LO32)
        p = np.float32(1.0 / 5040.0)
        p = p * r + np.float32(1.0 / 720.0)
        p = p * r + np.float32(1.0 / 120.0)
        p = p * r + np.float32(1.0 / 24.0)
        p = p * r + np.float32(1.0 / 6.0)
        p = p * r + np.float32(0.5)
        p = p * r + np.float32(1.0)
        y[j] = p * r + np.float32(1.0)
    for j in range(y.shape[0]):
        y[j] *= scale[j]
