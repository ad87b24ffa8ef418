"""Numba kernels of the stacked GRU unroll over ragged sequences: forward and backward, CPU.

The training unroll of every per-agent encoder runs here: one call per layer and pass
instead of ~20 tensor ops per time step. Sequences are *ragged*: sequence ``e`` of agent
``i`` occupies rows ``start[i, e] .. start[i, e] + length[i, e] - 1`` of that agent's row
axis and starts from a zero state; rows covered by no sequence are left as the caller
allocated them (zeros).

Arithmetic: the recurrent products accumulate in the input dtype in a fixed order with
fused multiply-adds (:func:`_add_vec_mat`; MKL's ``baddbmm`` blocks them differently, so
results agree with the tensor-op unroll to float rounding, not bit for bit); sigmoid and
tanh go through the vectorised float64 ``exp`` of :mod:`macmarl.networks.vmath`, so they
are correctly rounded to float32 but for rare ties. Gates in PyTorch's order r, z, n.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from macmarl.networks.vmath import exp_inplace


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def _add_vec_mat(x: np.ndarray, w: np.ndarray, acc: np.ndarray) -> None:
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


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def gru_forward(gi: np.ndarray, w_hh: np.ndarray, b_hh: np.ndarray, start: np.ndarray, length: np.ndarray,
                out: np.ndarray, rz: np.ndarray, n_gate: np.ndarray, gh_n: np.ndarray, save: bool) -> None:
    """Unroll every sequence from a zero state.

    ``gi [N, S, 3H]`` input gates (``x W_ih + b_ih``), ``w_hh [N, H, 3H]``, ``b_hh [N, 3H]``,
    ``start``/``length [N, E]`` -> ``out [N, S, H]``; with ``save`` also the sigmoid gates
    ``rz [N, S, 2H]``, ``n_gate [N, S, H]`` (tanh output) and ``gh_n [N, S, H]`` (the n part of
    ``h W_hh + b_hh``), which the backward pass reads.
    """
    N, _, G = gi.shape
    H = G // 3
    acc = np.empty(G, gi.dtype)
    h_last = np.zeros(H, gi.dtype)  # a local copy of the previous state: the matmul loop then vectorises
    gate = np.empty(G, gi.dtype)  # r | z | n of one row, rounded to the input dtype
    y = np.empty(G, np.float64)
    bits = np.empty(G, np.int64)
    scale = bits.view(np.float64)
    one = np.ones(1, gi.dtype)[0]  # a typed constant keeps the lerp in the input dtype
    for i in range(N):
        w = w_hh[i]
        b = b_hh[i]
        for e in range(start.shape[1]):
            s0 = start[i, e]
            h_last[:] = 0
            for t in range(length[i, e]):
                row = s0 + t
                g_in = gi[i, row]
                for j in range(G):
                    acc[j] = b[j]
                if t > 0:
                    _add_vec_mat(h_last, w, acc)
                for j in range(2 * H):
                    y[j] = -(np.float64(g_in[j]) + np.float64(acc[j]))
                exp_inplace(y[: 2 * H], bits, scale)
                for j in range(2 * H):
                    gate[j] = 1.0 / (1.0 + y[j])  # sigmoid
                for j in range(H):
                    gate[2 * H + j] = g_in[2 * H + j] + gate[j] * acc[2 * H + j]
                    y[2 * H + j] = -2.0 * np.float64(gate[2 * H + j])
                exp_inplace(y[2 * H:], bits, scale)
                h_row = out[i, row]
                for j in range(H):
                    gate[2 * H + j] = (1.0 - y[2 * H + j]) / (1.0 + y[2 * H + j])  # tanh(x) from exp(-2x)
                for j in range(H):
                    n = gate[2 * H + j]
                    z = gate[H + j]
                    h = h_last[j]
                    # torch.lerp(n, h, z), branch for branch
                    h_row[j] = n + z * (h - n) if z < 0.5 else h - (h - n) * (one - z)
                h_last[:] = h_row
                if save:
                    rz[i, row] = gate[: 2 * H]
                    n_gate[i, row] = gate[2 * H:]
                    gh_n[i, row] = acc[2 * H:]


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def gru_backward(d_out: np.ndarray, out: np.ndarray, rz: np.ndarray, n_gate: np.ndarray, gh_n: np.ndarray,
                 w_hh_t: np.ndarray, start: np.ndarray, length: np.ndarray, d_gi: np.ndarray, d_gh: np.ndarray,
                 h_prev: np.ndarray) -> None:
    """Back through every sequence from the saved gates.

    ``d_out [N, S, H]`` and ``w_hh_t [N, 3H, H]`` (``w_hh`` transposed, contiguous) ->
    ``d_gi [N, S, 3H]`` (gradient of the input gates), ``d_gh [N, S, 3H]`` (of ``h W_hh + b_hh``)
    and ``h_prev [N, S, H]`` (each row's previous state): the weight and bias gradients are then
    one matmul and one sum over all rows.
    """
    N, _, H = out.shape
    G = 3 * H
    carry = np.zeros(H, out.dtype)
    dg = np.empty(G, out.dtype)  # this row's d_gh, local so that the carry loop vectorises
    one = np.ones(1, out.dtype)[0]
    for i in range(N):
        wt = w_hh_t[i]
        for e in range(start.shape[1]):
            s0 = start[i, e]
            carry[:] = 0
            for t in range(length[i, e] - 1, -1, -1):
                row = s0 + t
                g_out, gates, n_row, ghn_row = d_out[i, row], rz[i, row], n_gate[i, row], gh_n[i, row]
                hp_row, dgi_row = h_prev[i, row], d_gi[i, row]
                if t > 0:
                    hp_row[:] = out[i, row - 1]  # else it stays zero (the caller's zeros)
                for j in range(H):
                    g = g_out[j] + carry[j]
                    r = gates[j]
                    z = gates[H + j]
                    n = n_row[j]
                    d_npre = g * ((one - z) * (one - n * n))
                    dg[j] = d_npre * ghn_row[j] * (r * (one - r))
                    dg[H + j] = g * (hp_row[j] - n) * (z * (one - z))
                    dg[2 * H + j] = d_npre * r
                    dgi_row[2 * H + j] = d_npre
                    carry[j] = g * z
                d_gh[i, row] = dg
                dgi_row[: 2 * H] = dg[: 2 * H]
                if t > 0:
                    _add_vec_mat(dg, wt, carry)
