"""The kernels' math (``macmarl.networks.numerics``) against numpy / torch over the whole input range:
each function to the accuracy its docstring states, edges (tiny and huge |x|, branch boundaries,
the clamps, +-inf, NaN) included."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from numba import njit

from macmarl.networks import numerics as nm

LD = np.longdouble  # 64-bit mantissa on x86: the reference for the float64 functions
RNG = np.random.default_rng(0)


def _ulps(ours: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """``|ours - ref|`` in units of the last place of ``ref`` rounded to ``ours``' dtype."""
    spacing = np.spacing(np.abs(ref.astype(ours.dtype))).astype(LD)
    return (np.abs(ours.astype(LD) - ref.astype(LD)) / spacing).astype(np.float64)


def _call(fn, x: np.ndarray) -> np.ndarray:
    """``fn`` of ``x``: ``exp`` and ``sigmoid`` work in place on a copy, ``tanh`` into a new array."""
    bits = nm.work_bits(x.shape[0], x)
    if fn is nm.tanh:
        out = np.empty_like(x)
        fn(x, out, bits)
        return out
    y = x.copy()
    fn(y, bits)
    return y


def _reference(x: np.ndarray, f) -> np.ndarray:
    """``f`` evaluated one precision above ``x``'s (float64 for float32, long double for float64)."""
    return f(x.astype(np.float64 if x.dtype == np.float32 else LD))


def _signed_log_range(lo: float, hi: float, n: int, dtype) -> np.ndarray:
    """``n`` magnitudes log-uniform in ``[10^lo, 10^hi]`` with random signs."""
    mag = 10.0 ** RNG.uniform(lo, hi, n)
    return (mag * RNG.choice([-1.0, 1.0], n)).astype(dtype)


# (dtype, exp's clamp interval, smallest decade of normal numbers)
DTYPES = [(np.float32, (-87.0, 88.0), -37), (np.float64, (-708.0, 708.0), -307)]


@pytest.mark.parametrize("dtype,clamp,_", DTYPES)
def test_exp_is_within_one_ulp_on_its_range_and_saturates_outside(dtype, clamp, _):
    lo, hi = clamp
    x = np.concatenate([np.linspace(lo, hi, 400_001), RNG.uniform(lo, hi, 200_000), RNG.uniform(-1, 1, 100_000),
                        (np.arange(-120, 121) + 0.5) * np.log(2.0)]).astype(dtype)  # ties of k = round(x / ln 2)
    x = x[(x >= lo) & (x <= hi)]
    assert _ulps(_call(nm.exp, x), _reference(x, np.exp)).max() <= 1.1
    edges = np.array([0.0, -0.0, lo - 1.0, hi + 1.0, -1e30, 1e30, -np.inf, np.inf, np.nan], dtype)
    got = _call(nm.exp, edges)
    sat_lo, sat_hi = _call(nm.exp, np.array([lo, hi], dtype))
    np.testing.assert_array_equal(got[:2], [1.0, 1.0])
    np.testing.assert_array_equal(got[2:8], [sat_lo, sat_hi, sat_lo, sat_hi, sat_lo, sat_hi])
    assert np.isnan(got[8])


def test_exp_dispatches_on_the_dtype_and_takes_its_work_space():
    assert nm.work_bits(3, np.zeros(1, np.float32)).dtype == np.int32
    assert nm.work_bits(3, np.zeros(1, np.float64)).dtype == np.int64
    x = np.linspace(-3, 3, 7)
    np.testing.assert_allclose(_call(nm.exp, x), np.exp(x), rtol=3e-16)
    np.testing.assert_allclose(_call(nm.exp, x.astype(np.float32)), np.exp(x), rtol=2e-7)


@pytest.mark.parametrize("dtype,clamp,_", DTYPES)
def test_sigmoid_is_within_three_ulp_above_the_clamp_floor(dtype, clamp, _):
    lo, hi = clamp
    x = np.concatenate([np.linspace(lo, hi, 400_001).astype(dtype), _signed_log_range(-40, 2.8, 200_000, dtype),
                        np.array([0.0, -0.0, np.finfo(dtype).tiny, np.finfo(dtype).smallest_subnormal], dtype)])
    x = x[x >= lo]
    assert _ulps(_call(nm.sigmoid, x), _reference(x, lambda v: 1 / (1 + np.exp(-v)))).max() <= 3.0
    below = _call(nm.sigmoid, np.array([lo - 1.0, -1e30, -np.inf], dtype))
    assert np.all(below >= 0) and np.all(below < 1e-37)  # the clamp's floor, not the exact tiny value
    top = _call(nm.sigmoid, np.array([hi + 1.0, 1e30, np.inf, np.nan], dtype))
    np.testing.assert_array_equal(top[:3], [1.0, 1.0, 1.0])
    assert np.isnan(top[3])


@pytest.mark.parametrize("dtype,_,tiny_decade", DTYPES)
def test_tanh_keeps_its_relative_accuracy_from_the_smallest_to_the_largest_argument(dtype, _, tiny_decade):
    branch = np.float64(0.625)  # the polynomial / exp branch boundary
    near = np.concatenate([np.nextafter(branch, -1.0) - np.arange(50) * 1e-9, branch + np.arange(50) * 1e-9])
    x = np.concatenate([np.linspace(-25, 25, 400_001).astype(dtype),
                        _signed_log_range(tiny_decade - 8, 1.5, 400_000, dtype),  # subnormals included
                        np.array([1e-12, -1e-12, 3e-10, np.finfo(dtype).tiny], dtype), near.astype(dtype)])
    x = x[x != 0]
    ulps = _ulps(_call(nm.tanh, x), _reference(x, np.tanh))
    assert ulps.max() <= 2.0
    # the (1 - e) / (1 + e) form this replaces returned 0 or garbage below ~1e-9: here tanh(x) = x
    small = np.array([1e-12, -3e-10, 1e-30], dtype)
    np.testing.assert_array_equal(_call(nm.tanh, small), small)
    edges = _call(nm.tanh, np.array([np.inf, -np.inf, 1e30, -1e30, 0.0, np.nan], dtype))
    np.testing.assert_array_equal(edges[:5], [1.0, -1.0, 1.0, -1.0, 0.0])
    assert np.isnan(edges[5])


@njit(cache=False)
def _lerp_all(start, end, weight, out):
    for i in range(start.shape[0]):
        out[i] = nm.lerp(start[i], end[i], weight[i])


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_lerp_is_torch_lerp_bit_for_bit_and_exact_at_both_ends(dtype):
    n = 200_000
    start, end = (RNG.standard_normal((2, n)) * 10.0 ** RNG.integers(-5, 5, (2, n))).astype(dtype)
    weight = RNG.random(n).astype(dtype)
    half = dtype(0.5)
    weight[:8] = [0.0, 1.0, half, np.nextafter(half, dtype(0)), np.nextafter(half, dtype(1)), -0.25, 1.5,
                  np.nextafter(dtype(1), dtype(0))]  # ends, the branch tie and its neighbours, extrapolation
    out = np.empty_like(start)
    _lerp_all(start, end, weight, out)
    ref = torch.lerp(torch.from_numpy(start), torch.from_numpy(end), torch.from_numpy(weight)).numpy()
    np.testing.assert_array_equal(out, ref)
    assert out[0] == start[0] and out[1] == end[1]


@pytest.mark.parametrize("dtype,rtol", [(np.float64, 1e-13), (np.float32, 2e-5)])
@pytest.mark.parametrize("k", [1, 7, 8, 9, 64, 67])
@pytest.mark.parametrize("rows", [0, 1, 5])
def test_dense_products_equal_numpy_for_every_block_remainder(dtype, rtol, k, rows):
    x = RNG.standard_normal((6, k)).astype(dtype)  # one row more than used: it must not be read
    w = RNG.standard_normal((k, 13)).astype(dtype)
    b = RNG.standard_normal(13).astype(dtype)
    out = np.full((6, 13), 7.0, dtype)
    nm.dense(x, rows, w, b, out)
    ref = b + x[:rows].astype(np.float64) @ w.astype(np.float64)
    scale = np.abs(x[:rows]).astype(np.float64) @ np.abs(w).astype(np.float64) + np.abs(b)
    assert np.all(np.abs(out[:rows] - ref) <= rtol * scale)
    assert np.all(out[rows:] == 7.0)  # rows past ``rows`` untouched
    acc = np.ones((6, 13), dtype)
    nm.add_matmul(x, rows, w, acc)
    assert np.all(np.abs(acc[:rows] - (1.0 + ref - b)) <= rtol * (scale + 1.0)) and np.all(acc[rows:] == 1.0)
    for r in range(rows):  # the rows go through the one vector-matrix product, bit for bit
        one = np.ones(13, dtype)
        nm.add_vec_mat(x[r], w, one)
        np.testing.assert_array_equal(one, acc[r])


def _gelu(x: np.ndarray) -> np.ndarray:
    y = np.empty_like(x)
    nm.gelu_forward(x, y, nm.gelu_constants(x.dtype))
    return y


def _gelu_grad(x: np.ndarray, d_y: np.ndarray) -> np.ndarray:
    d_x = np.empty_like(x)
    nm.gelu_backward(x, d_y, d_x, nm.gelu_constants(x.dtype))
    return d_x


def _torch_gelu_and_grad(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    t = torch.from_numpy(x.astype(np.float64)).requires_grad_(True)
    y = torch.nn.functional.gelu(t, approximate="tanh")
    y.sum().backward()
    return y.detach().numpy(), t.grad.numpy()


def test_float32_gelu_and_its_backward_against_torch_in_float64():
    x = np.concatenate([np.linspace(-12, 12, 600_001), _signed_log_range(-30, 1, 100_000, np.float64),
                        [0.0, 9.999, 10.0, 10.001, -10.0]]).astype(np.float32)  # 10: where the clamp starts
    ref, d_ref = _torch_gelu_and_grad(x)
    y = _gelu(x)
    ulp_x = np.spacing(np.maximum(np.abs(x), np.float32(1e-30))).astype(np.float64)
    assert (np.abs(y - ref) / ulp_x).max() <= 2.0  # a few ulp of x (the result cancels where x < 0)
    d_y = RNG.standard_normal(x.shape[0]).astype(np.float32)
    d_x = _gelu_grad(x, d_y)
    assert np.abs(d_x - d_y * d_ref).max() <= 4e-6 * np.abs(d_y).max()
    torch32 = torch.from_numpy(x).requires_grad_(True)  # torch's own float32 backward, for scale
    torch.nn.functional.gelu(torch32, approximate="tanh").backward(torch.from_numpy(d_y))
    assert np.abs(d_x - d_y * d_ref).max() <= 4.0 * np.abs(torch32.grad.numpy() - d_y * d_ref).max()


def test_float64_gelu_and_its_backward_against_a_long_double_evaluation():
    x = np.concatenate([np.linspace(-12, 12, 200_001), _signed_log_range(-300, 1, 50_000, np.float64)])
    k0, k1, v = np.sqrt(LD(2) / LD(np.pi)), LD(0.044715), x.astype(LD)
    s = 1 / (1 + np.exp(-2 * k0 * (v + k1 * v ** 3)))  # x sigmoid(...) = 0.5 x (1 + tanh(...)), no cancellation
    slope = v * s * (1 - s) * 2 * k0 * (1 + 3 * k1 * v * v)
    # relative error ~ eps |argument of exp|: the argument's own rounding, amplified by exp
    cond = 1e-15 * (1 + np.abs(2 * k0 * (v + k1 * v ** 3)))
    inside = np.abs(x) <= 10.0  # beyond, the clamp: see test_gelu_is_finite_and_flat_at_huge_arguments
    assert np.all((np.abs(_gelu(x) - v * s) <= cond * np.abs(v * s))[inside])
    assert np.all((np.abs(_gelu_grad(x, np.ones_like(x)) - (s + slope)) <= cond * (s + np.abs(slope)))[inside])
    # torch's float64 GELU, for good measure (it cancels where x < 0, hence the absolute tolerance)
    ref, d_ref = _torch_gelu_and_grad(x)
    np.testing.assert_allclose(_gelu(x), ref, rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(_gelu_grad(x, np.ones_like(x)), d_ref, rtol=1e-13, atol=1e-14)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_gelu_is_finite_and_flat_at_huge_arguments(dtype):
    big = np.array([1e4, 1e20, np.finfo(dtype).max, -1e4, -1e20, -np.finfo(dtype).max], dtype)
    y, d = _gelu(big), _gelu_grad(big, np.ones_like(big))
    np.testing.assert_array_equal(y[:3], big[:3])  # gelu(x) = x up there
    assert np.all(np.abs(y[3:]) <= np.abs(big[3:]) * 1e-37)
    np.testing.assert_array_equal(d[:3], [1.0, 1.0, 1.0])  # no inf * 0 from an overflowing cube
    assert np.all(np.abs(d[3:]) < 1e-34)
    edges = _gelu(np.array([np.inf, np.nan], dtype))
    assert edges[0] == np.inf and np.isnan(edges[1])
    assert np.isnan(_gelu_grad(np.array([np.nan], dtype), np.ones(1, dtype))[0])


def test_the_critic_gelu_backward_in_float32_through_autograd():
    """``attention.GeluTanh`` (the kernels behind the critic's MLP) on float32 tensors: its backward
    equals torch's float64 derivative to the float32 kernel's bound."""
    from macmarl.networks.attention import GeluTanh

    x = (torch.randn(3000, 64) * 3).requires_grad_(True)
    d_y = torch.randn(3000, 64)
    GeluTanh.apply(x).backward(d_y)
    assert x.grad.dtype == torch.float32
    x64 = x.detach().double().requires_grad_(True)
    torch.nn.functional.gelu(x64, approximate="tanh").backward(d_y.double())
    assert (x.grad.double() - x64.grad).abs().max() <= 4e-6 * d_y.abs().max()
