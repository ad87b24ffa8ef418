"""The packed GRU unroll (``macmarl.networks.gru_sequence``): both backends (numba kernels on the
CPU, tensor ops elsewhere) against autograd through ``StackedGRU.step`` along each sequence."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from macmarl.networks.gru_sequence import KernelUnroll, Packing, TensorOpUnroll
from macmarl.networks.stacked import StackedGRU

BACKENDS = [KernelUnroll, TensorOpUnroll]


def _ragged(lengths: list[list[int]], rows_pad: int = 0) -> Packing:
    """Sequences laid out one after the other per agent, ``rows_pad`` uncovered rows at the end."""
    length = np.array(lengths, dtype=np.int64)
    start = np.cumsum(length, axis=1) - length
    return Packing(start, length, int(length.sum(axis=1).max()) + rows_pad)


def _stepped(g: StackedGRU, x: torch.Tensor, packing: Packing) -> torch.Tensor:
    """Reference: ``StackedGRU.step`` along every sequence (autograd records it), zeros elsewhere."""
    N, S, _ = x.shape
    rows = [[torch.zeros(g.hidden, dtype=x.dtype)] * S for _ in range(N)]
    for i in range(N):
        for s0, L in zip(packing.start[i], packing.length[i]):
            h = torch.zeros(1, 1, g.hidden, dtype=x.dtype)
            for t in range(L):
                b_ih, w_ih, b_hh, w_hh = (p[i:i + 1] for p in (g.b_ih, g.w_ih, g.b_hh, g.w_hh))
                gi = torch.baddbmm(b_ih, x[i:i + 1, s0 + t][None], w_ih)
                h = g._cell(gi[..., : 2 * g.hidden], gi[..., 2 * g.hidden:], h, b_hh, w_hh)
                rows[i][s0 + t] = h[0, 0]
    return torch.stack([torch.stack(r) for r in rows])


def _unroll(backend, g: StackedGRU, x: torch.Tensor, packing: Packing) -> torch.Tensor:
    b_ih, w_ih, b_hh, w_hh = g.tensors()
    return backend.apply(torch.baddbmm(b_ih, x, w_ih), b_hh, w_hh, packing)


LENGTHS = [[3, 1, 4], [2, 5, 0]]  # an empty sequence and sequences of one step included


@pytest.mark.parametrize("backend", BACKENDS)
def test_unroll_equals_stepping_each_sequence(backend):
    torch.manual_seed(0)
    g = StackedGRU(2, 3, 5)
    packing = _ragged(LENGTHS, rows_pad=2)
    x = torch.randn(2, packing.rows, 3)
    with torch.no_grad():
        ref = _stepped(g, x, packing)
        fast = _unroll(backend, g, x, packing)
    torch.testing.assert_close(fast, ref, atol=1e-6, rtol=1e-5)  # float32 rounding, different sum order
    assert torch.all(fast[1, 7:] == 0)  # rows no sequence covers stay zero
    # no state leaks between sequences: changing sequence 0 of agent 0 leaves its sequence 1 alone
    x2 = x.clone()
    x2[0, :3] += 1.0
    with torch.no_grad():
        moved = _unroll(backend, g, x2, packing)
    assert torch.equal(moved[0, 3:], fast[0, 3:]) and not torch.equal(moved[0, :3], fast[0, :3])


@pytest.mark.parametrize("backend", BACKENDS)
def test_unroll_gradients_equal_autograd_through_the_steps(backend):
    torch.manual_seed(1)
    g = StackedGRU(2, 3, 4).double()
    packing = _ragged(LENGTHS, rows_pad=1)
    x = torch.randn(2, packing.rows, 3, dtype=torch.float64, requires_grad=True)
    weight = torch.randn(2, packing.rows, 4, dtype=torch.float64)  # a loss weighting every output differently

    def grads(fn):
        for p in (*g.parameters(), x):
            p.grad = None
        (fn() * weight).sum().backward()
        return [p.grad.clone() for p in (*g.parameters(), x)]

    ref = grads(lambda: _stepped(g, x, packing))
    fast = grads(lambda: _unroll(backend, g, x, packing))
    for a, b in zip(fast, ref):
        torch.testing.assert_close(a, b, atol=1e-12, rtol=1e-10)


@pytest.mark.parametrize("backend", BACKENDS)
def test_unroll_passes_gradcheck(backend):
    torch.manual_seed(3)
    N, H = 2, 2
    packing = _ragged([[2, 3], [4, 1]])
    args = (torch.randn(N, packing.rows, 3 * H, dtype=torch.float64, requires_grad=True),
            torch.randn(N, 1, 3 * H, dtype=torch.float64, requires_grad=True),
            torch.randn(N, H, 3 * H, dtype=torch.float64, requires_grad=True))
    assert torch.autograd.gradcheck(lambda *a: backend.apply(*a, packing), args)


def test_float32_kernel_matches_the_tensor_op_backend_on_a_long_batch():
    torch.manual_seed(4)
    g = StackedGRU(3, 16, 64)
    lengths = torch.randint(1, 120, (3, 8)).tolist()
    packing = _ragged(lengths)
    x = torch.randn(3, packing.rows, 16, requires_grad=True)
    outs, grads = [], []
    for backend in BACKENDS:
        y = _unroll(backend, g, x, packing)
        (gx,) = torch.autograd.grad(y.square().sum(), x)
        outs.append(y.detach())
        grads.append(gx)
    torch.testing.assert_close(outs[0], outs[1], atol=2e-6, rtol=1e-5)
    torch.testing.assert_close(grads[0], grads[1], atol=2e-5, rtol=1e-4)


def test_packing_of_a_mask_lays_sequences_out_in_order():
    sel = torch.tensor([[[1, 0, 1, 1], [0, 0, 0, 0], [1, 1, 0, 0]],
                        [[1, 1, 1, 1], [1, 0, 0, 0], [0, 0, 0, 0]]], dtype=torch.bool)
    packing, flat = Packing.of_mask(sel)
    assert packing.start.tolist() == [[0, 3, 3], [0, 4, 5]] and packing.length.tolist() == [[3, 0, 2], [4, 1, 0]]
    assert packing.rows == 5
    assert flat.tolist() == [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]  # row-major order of the true entries, agent 1 at 5
    padded = Packing.padded(2, 3, 4)
    assert padded.start.tolist() == [[0, 4, 8]] * 2 and padded.length.tolist() == [[4, 4, 4]] * 2



@pytest.mark.parametrize("backend", BACKENDS)
def test_a_single_agent_unrolls_and_backpropagates_like_stepping(backend):
    torch.manual_seed(5)
    g = StackedGRU(1, 3, 6).double()
    packing = _ragged([[4, 0, 2]], rows_pad=1)
    x = torch.randn(1, packing.rows, 3, dtype=torch.float64, requires_grad=True)

    def grads(fn):
        for p in (*g.parameters(), x):
            p.grad = None
        y = fn()
        (y * torch.linspace(-1, 1, y.numel(), dtype=y.dtype).reshape(y.shape)).sum().backward()
        return [y.detach(), *(p.grad.clone() for p in (*g.parameters(), x))]

    for a, b in zip(grads(lambda: _unroll(backend, g, x, packing)), grads(lambda: _stepped(g, x, packing))):
        torch.testing.assert_close(a, b, atol=1e-12, rtol=1e-10)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("n_agents,lengths", [(2, [[0, 0], [0, 0]]), (0, [[]]), (3, [[0], [0], [0]])])
def test_an_empty_batch_gives_empty_outputs_and_zero_gradients(backend, n_agents, lengths):
    torch.manual_seed(6)
    H = 4
    length = np.zeros((n_agents, len(lengths[0])), np.int64)
    packing = Packing(length.copy(), length, 0)
    gi = torch.randn(n_agents, 0, 3 * H, requires_grad=True)
    b_hh = torch.randn(n_agents, 1, 3 * H, requires_grad=True)
    w_hh = torch.randn(n_agents, H, 3 * H, requires_grad=True)
    y = backend.apply(gi, b_hh, w_hh, packing)
    assert y.shape == (n_agents, 0, H)
    d_gi, d_b, d_w = torch.autograd.grad(y.sum(), (gi, b_hh, w_hh), allow_unused=False)
    assert d_gi.shape == gi.shape and d_b.shape == b_hh.shape and d_w.shape == w_hh.shape
    assert not d_b.any() and not d_w.any()


@pytest.mark.parametrize("backend", BACKENDS)
def test_full_blocks_of_the_recurrent_products_at_h64_equal_autograd_in_float64(backend):
    """H = 64: the forward's products run over 64 rows of ``w_hh`` (eight full blocks of eight)
    and the backward's over 192 rows of its transpose, the paper's Overcooked width."""
    torch.manual_seed(7)
    g = StackedGRU(2, 5, 64).double()
    with torch.no_grad():  # gates away from saturation, so that every block's products matter
        g.w_hh.mul_(3.0)
        g.b_hh.add_(0.3 * torch.randn_like(g.b_hh))
    packing = _ragged([[6, 1, 3], [2, 0, 7]])
    x = torch.randn(2, packing.rows, 5, dtype=torch.float64, requires_grad=True)
    weight = torch.randn(2, packing.rows, 64, dtype=torch.float64)

    def grads(fn):
        for p in (*g.parameters(), x):
            p.grad = None
        y = fn()
        (y * weight).sum().backward()
        return [y.detach(), *(p.grad.clone() for p in (*g.parameters(), x))]

    ref = grads(lambda: _stepped(g, x, packing))
    fast = grads(lambda: _unroll(backend, g, x, packing))
    assert ref[3].abs().max() > 1e-2  # the w_hh gradient is not negligible
    for a, b in zip(fast, ref):
        torch.testing.assert_close(a, b, atol=1e-12, rtol=1e-10)


@pytest.mark.parametrize("backend", BACKENDS)
def test_an_in_place_weight_change_before_backward_raises(backend):
    """The CPU backend reads ``w_hh`` through a NumPy view in its backward: a change in place (an
    optimiser step) between forward and backward must raise, as autograd does, not give wrong gradients."""
    torch.manual_seed(8)
    g = StackedGRU(2, 3, 4)
    packing = _ragged(LENGTHS)
    x = torch.randn(2, packing.rows, 3)
    y = _unroll(backend, g, x, packing)
    with torch.no_grad():
        g.w_hh.add_(1.0)
    with pytest.raises(RuntimeError, match="modified by an inplace operation"):
        y.sum().backward()
    # unchanged weights: the backward runs
    _unroll(backend, g, x, packing).sum().backward()
    assert g.w_hh.grad is not None and g.w_hh.grad.abs().sum() > 0
