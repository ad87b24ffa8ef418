"""A stacked GRU unroll with a hand-written backward pass: the training hot path of every encoder.

Letting autograd record the step-by-step unroll costs ~10 graph nodes per step and, in the
backward pass, two tiny batched matmuls per step (one of them for the weight gradient).
:class:`GRUSequence` runs the same forward ops (so outputs are bitwise those of
``StackedGRU.step`` applied step by step), saves the gates, and in the backward pass
precomputes every gate derivative for all steps at once; the sequential part is then one
multiply and one ``baddbmm`` per step, and the weight and bias gradients are one matmul
and one sum over all steps. Gradients equal autograd's up to float rounding (the sums are
taken in a different order); ``tests/test_gru_sequence.py`` checks them in float64.

Shapes: ``N`` agents (stacked weights), ``R`` rows, ``T`` steps, ``H`` hidden units; gates
in PyTorch's order r, z, n.
"""

from __future__ import annotations

import torch
from torch.autograd.function import once_differentiable


def gru_forward(gi: torch.Tensor, h0: torch.Tensor, b_hh: torch.Tensor, w_hh: torch.Tensor,
                save: bool = False) -> tuple[torch.Tensor, ...]:
    """Unroll from time-major input gates ``gi [T, N, R, 3H]`` (``x W_ih + b_ih``) and ``h0 [N, R, H]``.

    Returns ``(out [T, N, R, H],)`` or, with ``save``, also the gates the backward pass needs:
    ``rz [T, N, R, 2H]`` (sigmoid outputs), ``n [T, N, R, H]`` and ``gh [T, N, R, 3H]``.
    """
    T, N, R, G = gi.shape
    H = G // 3
    out = gi.new_empty(T, N, R, H)
    rz = gi.new_empty(T, N, R, 2 * H) if save else None
    n_all = gi.new_empty(T, N, R, H) if save else None
    gh_all = gi.new_empty(T, N, R, G) if save else None
    h = h0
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


class GRUSequence(torch.autograd.Function):
    """``apply(gi [T, N, R, 3H], h0 [N, R, H], b_hh [N, 1, 3H], w_hh [N, H, 3H]) -> out [T, N, R, H]``."""

    @staticmethod
    def forward(ctx, gi: torch.Tensor, h0: torch.Tensor, b_hh: torch.Tensor, w_hh: torch.Tensor) -> torch.Tensor:
        out, rz, n, gh = gru_forward(gi, h0, b_hh, w_hh, save=True)
        ctx.save_for_backward(h0, w_hh, out, rz, n, gh)
        return out

    @staticmethod
    @once_differentiable
    def backward(ctx, d_out: torch.Tensor):
        h0, w_hh, out, rz, n, gh = ctx.saved_tensors
        T, N, R, H = out.shape
        h_prev = torch.cat([h0[None], out[:-1]], dim=0)
        r, z = rz[..., :H], rz[..., H:]
        # d h_t / d(pre-activations), all steps at once; g_t (the total gradient reaching h_t)
        # multiplies each of them: d pre_r = g K_r, d pre_z = g K_z, d gh_n = g K_n, d gi_n = g A.
        a = (1.0 - z) * (1.0 - n * n)
        k_gh = torch.stack([a * gh[..., 2 * H:] * r * (1.0 - r), (h_prev - n) * z * (1.0 - z), a * r], dim=3)
        w_t = w_hh.transpose(1, 2).contiguous()  # [N, 3H, H]
        d_out = d_out.contiguous()
        g_all = torch.empty_like(out)
        d_gh = torch.empty_like(gh).view(T, N, R, 3, H)
        carry = torch.zeros_like(h0)
        for t in range(T - 1, -1, -1):
            g = torch.add(d_out[t], carry, out=g_all[t])
            torch.mul(k_gh[t], g[..., None, :], out=d_gh[t])
            carry = torch.baddbmm(g * z[t], d_gh[t].view(N, R, 3 * H), w_t)
        d_gh = d_gh.view(T, N, R, 3 * H)
        d_gi = torch.cat([d_gh[..., : 2 * H], g_all * a], dim=-1) if ctx.needs_input_grad[0] else None
        d_h0 = carry if ctx.needs_input_grad[1] else None
        d_b = d_gh.sum(dim=(0, 2))[:, None] if ctx.needs_input_grad[2] else None
        d_w = None
        if ctx.needs_input_grad[3]:
            hp = h_prev.permute(1, 3, 0, 2).reshape(N, H, T * R)
            d_w = torch.bmm(hp, d_gh.permute(1, 0, 2, 3).reshape(N, T * R, 3 * H))
        return d_gi, d_h0, d_b, d_w
