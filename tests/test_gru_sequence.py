"""The fused GRU unroll (``macmarl.networks.gru_sequence``): forward bitwise equal to stepping,
gradients equal to autograd through the step-by-step cell."""

from __future__ import annotations

import pytest
import torch

from macmarl.networks.gru_sequence import GRUSequence
from macmarl.networks.stacked import StackedGRU


def _autograd_unroll(g: StackedGRU, x: torch.Tensor, h0: torch.Tensor) -> torch.Tensor:
    """Reference: autograd through ``StackedGRU.step`` applied step by step -> ``[N, R, T, H]``."""
    h, outs = h0, []
    for t in range(x.shape[2]):
        h = g.step(x[:, :, t], h)
        outs.append(h)
    return torch.stack(outs, dim=2)


def test_unroll_forward_is_bitwise_the_cell_loop():
    torch.manual_seed(0)
    g = StackedGRU(3, 4, 6)
    x = torch.randn(3, 5, 9, 4)
    b_ih, w_ih, b_hh, w_hh = (p.detach() for p in (g.b_ih, g.w_ih, g.b_hh, g.w_hh))
    gi = torch.baddbmm(b_ih, x.reshape(3, 45, 4), w_ih).reshape(3, 5, 9, 18)  # input gates as unroll has them
    h, ref = torch.zeros(3, 5, 6), []
    for t in range(9):
        h = g._cell(gi[:, :, t, :12], gi[:, :, t, 12:], h, b_hh, w_hh)
        ref.append(h)
    ref = torch.stack(ref, dim=2)
    with torch.no_grad():
        assert torch.equal(g.unroll(x), ref)
    assert torch.equal(g.unroll(x), ref)  # the autograd path's forward too
    with torch.no_grad():  # and stepping agrees to rounding (its input gates come from per-step matmuls)
        torch.testing.assert_close(_autograd_unroll(g, x, torch.zeros(3, 5, 6)), ref, atol=1e-6, rtol=1e-5)


@pytest.mark.parametrize("T", [1, 2, 7])
def test_unroll_gradients_equal_autograd(T):
    torch.manual_seed(T)
    g = StackedGRU(2, 3, 4).double()
    x = torch.randn(2, 3, T, 3, dtype=torch.float64, requires_grad=True)
    h0 = torch.randn(2, 3, 4, dtype=torch.float64, requires_grad=True)
    weight = torch.randn(2, 3, T, 4, dtype=torch.float64)  # a loss that weights every output differently

    def grads(fn):
        for p in (*g.parameters(), x, h0):
            p.grad = None
        (fn() * weight).sum().backward()
        return [p.grad.clone() for p in (*g.parameters(), x, h0)]

    ref = grads(lambda: _autograd_unroll(g, x, h0))
    fast = grads(lambda: g.unroll(x, h0))
    for a, b in zip(fast, ref):
        torch.testing.assert_close(a, b, atol=1e-12, rtol=1e-10)


def test_gru_sequence_passes_gradcheck():
    torch.manual_seed(3)
    T, N, R, H = 4, 2, 3, 2
    args = (torch.randn(T, N, R, 3 * H, dtype=torch.float64, requires_grad=True),
            torch.randn(N, R, H, dtype=torch.float64, requires_grad=True),
            torch.randn(N, 1, 3 * H, dtype=torch.float64, requires_grad=True),
            torch.randn(N, H, 3 * H, dtype=torch.float64, requires_grad=True))
    assert torch.autograd.gradcheck(GRUSequence.apply, args)
