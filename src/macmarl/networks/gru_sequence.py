"""The stacked GRU unroll over ragged sequences, with a hand-written backward: the training
hot path of every per-agent encoder.

Sequences are *packed*: agent ``i``'s sequences lie one after the other on its row axis
(:class:`Packing`), so the layers before the recurrence run on real steps only and the
unroll skips padding. ``gru_unroll(gi, b_hh, w_hh, packing)`` maps input gates
``gi [N, S, 3H]`` (``x W_ih + b_ih``) to outputs ``[N, S, H]`` (zeros on rows no sequence
covers), each sequence from a zero state; gates in PyTorch's order r, z, n.

Two backends, one recurrence:

* CPU tensors: the numba kernels of :mod:`macmarl.networks.gru_kernels`, one call per layer
  and pass for the forward and one for the backward (the weight and bias gradients are then
  one ``bmm`` and one sum over all rows);
* other devices: the same recurrence as tensor ops, one step of every sequence at a time on
  a padded time-major copy, with the gate derivatives of all steps computed at once in the
  backward pass (one multiply and one ``baddbmm`` per step).

Both compute the recurrence in float32 (float64 inputs stay float64) whatever the input gates'
dtype: under bf16 autocast the input gates arrive in bf16, the outputs leave in float32 and the
gradients return in each input's dtype, on every device.

They agree to float rounding (different summation orders); ``tests/test_gru_sequence.py``
checks both against autograd through ``StackedGRU.step``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch
from torch.autograd.function import once_differentiable

from macmarl.networks import gru_kernels
from macmarl.networks.kernel_arrays import as_dtype, compute_dtype, kernel_array, torch_dtype, uses_kernels


@dataclass
class Packing:
    """Ragged sequences of ``N`` agents: sequence ``e`` of agent ``i`` is rows
    ``start[i, e] .. start[i, e] + length[i, e] - 1`` of that agent's ``rows``-long axis."""

    start: np.ndarray  # [N, E] int64
    length: np.ndarray  # [N, E] int64
    rows: int
    _padded: dict = field(default_factory=dict, repr=False)  # device -> (pad, unpad) of the tensor-op backend

    @staticmethod
    def padded(n: int, r: int, t: int) -> Packing:
        """``r`` full-length sequences of ``t`` steps per agent, row ``r_ * t + t_`` (a reshaped ``[N, R, T]``)."""
        start = np.broadcast_to(np.arange(r, dtype=np.int64) * t, (n, r)).copy()
        return Packing(start, np.full((n, r), t, dtype=np.int64), r * t)

    @staticmethod
    def of_mask(sel: torch.Tensor) -> tuple[Packing, torch.Tensor]:
        """Pack the ``True`` entries of ``sel [N, E, C]`` (in order along ``C``) as agent ``i``'s sequence ``e``.

        Returns the packing and ``flat [n_true]``: the row of every true entry (in
        ``sel.nonzero()`` order) in the flattened ``[N * rows]`` axis.
        """
        length = sel.sum(dim=2)  # [N, E]
        total = length.sum(dim=1)  # [N]
        start = torch.cumsum(length, dim=1) - length
        rows = max(int(total.max()), 1) if total.numel() else 1
        i, e, _ = sel.nonzero(as_tuple=True)
        rank = torch.cumsum(sel, dim=2)[sel] - 1
        flat = i * rows + start[i, e] + rank
        return Packing(start.cpu().numpy().astype(np.int64), length.cpu().numpy().astype(np.int64), rows), flat

    def pad_index(self, device: torch.device) -> tuple[torch.Tensor, torch.Tensor]:
        """``(pad [T, N, E], unpad [N * rows])`` of the tensor-op backend: where each padded time-major
        position reads in the flattened rows (``N * rows`` = an appended zero row), and back."""
        key = str(device)
        if key not in self._padded:
            N, E = self.start.shape
            T = max(int(self.length.max()), 1) if self.length.size else 1
            t = np.arange(T)[:, None, None]
            real = t < self.length[None]
            pad = np.where(real, np.arange(N)[None, :, None] * self.rows + self.start[None] + t, N * self.rows)
            unpad = np.full(N * self.rows, T * N * E, dtype=np.int64)
            unpad[pad[real]] = np.flatnonzero(real)
            self._padded[key] = (torch.from_numpy(pad).to(device), torch.from_numpy(unpad).to(device))
        return self._padded[key]


def gru_unroll(gi: torch.Tensor, b_hh: torch.Tensor, w_hh: torch.Tensor, packing: Packing) -> torch.Tensor:
    """``gi [N, S, 3H]``, ``b_hh [N, 1, 3H]``, ``w_hh [N, H, 3H]`` -> ``[N, S, H]`` (see the module docstring)."""
    fn = KernelUnroll if uses_kernels(gi.device) else TensorOpUnroll
    if torch.is_grad_enabled() and (gi.requires_grad or b_hh.requires_grad or w_hh.requires_grad):
        return fn.apply(gi, b_hh, w_hh, packing)
    with torch.no_grad():
        return fn.forward(None, gi, b_hh, w_hh, packing)


class KernelUnroll(torch.autograd.Function):
    """CPU backend: :func:`gru_kernels.gru_forward` / :func:`gru_kernels.gru_backward`."""

    @staticmethod
    def forward(ctx, gi: torch.Tensor, b_hh: torch.Tensor, w_hh: torch.Tensor, packing: Packing) -> torch.Tensor:
        x = kernel_array(gi)
        N, S, G = x.shape
        H = G // 3
        w = kernel_array(w_hh, torch_dtype(x))
        b = kernel_array(b_hh, torch_dtype(x)).reshape(N, G)
        save = ctx is not None
        out = np.zeros((N, S, H), x.dtype)
        rz = np.empty((N, S, 2 * H) if save else (1, 1, 1), x.dtype)
        n_gate = np.empty((N, S, H), x.dtype) if save else rz
        gh_n = np.empty((N, S, H), x.dtype) if save else rz
        gru_kernels.gru_forward(x, w, b, packing.start, packing.length, out, rz, n_gate, gh_n, save)
        if save:
            # NumPy arrays on ctx: the backward reads them without a round trip through tensors. ``w``
            # may be a view of the parameter; saving w_hh makes autograd's version check raise when
            # it is changed in place before the backward (as for any saved tensor)
            ctx.arrays, ctx.packing = (w, out, rz, n_gate, gh_n), packing
            ctx.save_for_backward(w_hh)
            ctx.dtypes = (gi.dtype, b_hh.dtype, w_hh.dtype)
        return torch.from_numpy(out)

    @staticmethod
    @once_differentiable
    def backward(ctx, d_out: torch.Tensor):
        _ = ctx.saved_tensors  # unpacking raises if w_hh was modified in place since the forward
        w, out, rz, n_gate, gh_n = ctx.arrays
        packing = ctx.packing
        N, S, H = out.shape
        d_gi = np.zeros((N, S, 3 * H), out.dtype)
        d_gh = np.zeros((N, S, 3 * H), out.dtype)
        h_prev = np.zeros((N, S, H), out.dtype)
        gru_kernels.gru_backward(kernel_array(d_out, torch_dtype(out)), out, rz, n_gate, gh_n,
                                 np.ascontiguousarray(w.transpose(0, 2, 1)), packing.start, packing.length,
                                 d_gi, d_gh, h_prev)
        gi_dt, b_dt, w_dt = ctx.dtypes
        d_b = as_dtype(torch.from_numpy(d_gh.sum(axis=1, keepdims=True)), b_dt) if ctx.needs_input_grad[1] else None
        d_w = None
        if ctx.needs_input_grad[2]:
            d_w = as_dtype(torch.bmm(torch.from_numpy(h_prev).transpose(1, 2), torch.from_numpy(d_gh)), w_dt)
        return as_dtype(torch.from_numpy(d_gi), gi_dt) if ctx.needs_input_grad[0] else None, d_b, d_w, None


def _steps(gi: torch.Tensor, b_hh: torch.Tensor, w_hh: torch.Tensor, save: bool) -> tuple[torch.Tensor, ...]:
    """The recurrence as tensor ops on time-major ``gi [T, N, R, 3H]`` from a zero state ->
    ``out [T, N, R, H]`` and, with ``save``, ``rz``, ``n``, ``gh`` of every step."""
    T, N, R, G = gi.shape
    H = G // 3
    out = gi.new_empty(T, N, R, H)
    rz = gi.new_empty(T, N, R, 2 * H) if save else None
    n_all = gi.new_empty(T, N, R, H) if save else None
    gh_all = gi.new_empty(T, N, R, G) if save else None
    h = gi.new_zeros(N, R, H)
    for t in range(T):
        gh = torch.baddbmm(b_hh, h, w_hh, out=gh_all[t]) if save else torch.baddbmm(b_hh, h, w_hh)
        g = gi[t]
        pre = g[..., : 2 * H] + gh[..., : 2 * H]
        gates = torch.sigmoid(pre, out=rz[t]) if save else torch.sigmoid(pre)
        r, z = gates.chunk(2, dim=-1)
        n_pre = torch.addcmul(g[..., 2 * H:], r, gh[..., 2 * H:])
        n = torch.tanh(n_pre, out=n_all[t]) if save else torch.tanh(n_pre)
        h = torch.lerp(n, h, z, out=out[t])  # (1 - z) * n + z * h
    return (out, rz, n_all, gh_all) if save else (out,)


def _to_padded(x: torch.Tensor, pad: torch.Tensor) -> torch.Tensor:
    """Flattened rows ``[N, S, F]`` -> padded time-major ``[T, N, E, F]`` (zeros past each sequence's end)."""
    flat = x.reshape(-1, x.shape[-1])
    return torch.cat([flat, flat.new_zeros(1, flat.shape[1])])[pad]


def _to_rows(x: torch.Tensor, unpad: torch.Tensor, n: int, rows: int) -> torch.Tensor:
    flat = x.reshape(-1, x.shape[-1])
    return torch.cat([flat, flat.new_zeros(1, flat.shape[1])])[unpad].reshape(n, rows, flat.shape[1])


class TensorOpUnroll(torch.autograd.Function):
    """Device backend: :func:`_steps` on a padded copy (positions past a sequence's end see zero
    input gates, and their outputs and gradients are dropped)."""

    @staticmethod
    def forward(ctx, gi: torch.Tensor, b_hh: torch.Tensor, w_hh: torch.Tensor, packing: Packing) -> torch.Tensor:
        N, S, G = gi.shape
        pad, unpad = packing.pad_index(gi.device)
        dt = compute_dtype(gi.dtype)
        with torch.autocast(gi.device.type, enabled=False):  # the recurrence stays float32 under bf16
            gi_t = _to_padded(gi.detach().to(dt), pad)
            b, w = b_hh.detach().to(dt), w_hh.detach().to(dt)
            if ctx is None:
                return _to_rows(_steps(gi_t, b, w, False)[0], unpad, N, S)
            out, rz, n, gh = _steps(gi_t, b, w, True)
            ctx.packing, ctx.dtypes = packing, (gi.dtype, b_hh.dtype, w_hh.dtype)
            ctx.save_for_backward(w, out, rz, n, gh)
            return _to_rows(out, unpad, N, S)

    @staticmethod
    @once_differentiable
    def backward(ctx, d_rows: torch.Tensor):
        w_hh, out, rz, n, gh = ctx.saved_tensors
        T, N, R, H = out.shape
        S = ctx.packing.rows
        pad, unpad = ctx.packing.pad_index(out.device)
        d_out = _to_padded(d_rows.to(out.dtype), pad)
        h_prev = torch.cat([out.new_zeros(1, N, R, H), out[:-1]], dim=0)
        r, z = rz[..., :H], rz[..., H:]
        # d h_t / d(pre-activations), all steps at once; g_t (the total gradient reaching h_t)
        # multiplies each of them: d pre_r = g K_r, d pre_z = g K_z, d gh_n = g K_n, d gi_n = g A.
        a = (1.0 - z) * (1.0 - n * n)
        k_gh = torch.stack([a * gh[..., 2 * H:] * r * (1.0 - r), (h_prev - n) * z * (1.0 - z), a * r], dim=3)
        w_t = w_hh.transpose(1, 2).contiguous()  # [N, 3H, H]
        g_all = torch.empty_like(out)
        d_gh = torch.empty_like(gh).view(T, N, R, 3, H)
        carry = torch.zeros_like(out[0])
        for t in range(T - 1, -1, -1):
            g = torch.add(d_out[t], carry, out=g_all[t])
            torch.mul(k_gh[t], g[..., None, :], out=d_gh[t])
            carry = torch.baddbmm(g * z[t], d_gh[t].view(N, R, 3 * H), w_t)
        d_gh = d_gh.view(T, N, R, 3 * H)
        gi_dt, b_dt, w_dt = ctx.dtypes
        d_gi = None
        if ctx.needs_input_grad[0]:
            d_gi = _to_rows(torch.cat([d_gh[..., : 2 * H], g_all * a], dim=-1), unpad, N, S).to(gi_dt)
        d_b = d_gh.sum(dim=(0, 2))[:, None].to(b_dt) if ctx.needs_input_grad[1] else None
        d_w = None
        if ctx.needs_input_grad[2]:
            hp = h_prev.permute(1, 3, 0, 2).reshape(N, H, T * R)
            d_w = torch.bmm(hp, d_gh.permute(1, 0, 2, 3).reshape(N, T * R, 3 * H)).to(w_dt)
        return d_gi, d_b, d_w, None
