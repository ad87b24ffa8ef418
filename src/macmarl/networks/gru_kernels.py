"""Numba kernels of the stacked GRU unroll over ragged sequences: forward and backward, CPU.

The training unroll of every per-agent encoder runs here: one call per layer and pass
instead of ~20 tensor ops per time step. Sequences are *ragged*: sequence ``e`` of agent
``i`` occupies rows ``start[i, e] .. start[i, e] + length[i, e] - 1`` of that agent's row
axis and starts from a zero state; rows covered by no sequence are left as the caller
allocated them (zeros).

Arithmetic: everything elementwise and the recurrent products come from
:mod:`macmarl.networks.numerics` and run in the input dtype (float32 data in float32, float64
in float64): the products accumulate in a fixed order with fused multiply-adds
(:func:`~macmarl.networks.numerics.add_vec_mat`; MKL's ``baddbmm`` blocks them differently, so
results agree with the tensor-op unroll to float rounding, not bit for bit), sigmoid and tanh
within a few ulp of the exact values, the lerp as ``torch.lerp``'s. Gates in PyTorch's order
r, z, n.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from macmarl.networks.numerics import add_vec_mat, lerp, sigmoid, tanh, work_bits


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
    acc = np.empty(G, gi.dtype)  # h W_hh + b_hh of one row
    h_last = np.zeros(H, gi.dtype)  # a local copy of the previous state: the product loop then vectorises
    gate = np.empty(G, gi.dtype)  # r | z | n of one row
    n_pre = np.empty(H, gi.dtype)
    bits = work_bits(G, gi)
    for i in range(N):
        w = w_hh[i]
        b = b_hh[i]
        for e in range(start.shape[1]):
            s0 = start[i, e]
            h_last[:] = 0
            for t in range(length[i, e]):
                row = s0 + t
                g_in = gi[i, row]
                acc[:] = b
                if t > 0:
                    add_vec_mat(h_last, w, acc)
                for j in range(2 * H):
                    gate[j] = g_in[j] + acc[j]
                sigmoid(gate[: 2 * H], bits)
                for j in range(H):
                    n_pre[j] = g_in[2 * H + j] + gate[j] * acc[2 * H + j]
                tanh(n_pre, gate[2 * H:], bits)
                h_row = out[i, row]
                for j in range(H):
                    h_row[j] = lerp(gate[2 * H + j], h_last[j], gate[H + j])  # (1 - z) n + z h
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
                    add_vec_mat(dg, wt, carry)
