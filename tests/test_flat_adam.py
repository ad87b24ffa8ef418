"""FlatAdam (``macmarl.algorithms.flat_adam``): torch's Adam on one flat buffer, same results and
the same checkpoint format as ``torch.optim.Adam``."""

from __future__ import annotations

import copy

import pytest
import torch

from macmarl.algorithms.flat_adam import FlatAdam

SHAPES = [(3, 5, 7), (3, 1, 7), (64,), (100, 3), (5,)]


def _params(seed: int = 0) -> list[torch.nn.Parameter]:
    torch.manual_seed(seed)
    return [torch.nn.Parameter(torch.randn(s)) for s in SHAPES]


def _step_both(a, oa, b, ob, seed):
    torch.manual_seed(seed)
    grads = [torch.randn_like(p) for p in a]
    oa.zero_grad()
    ob.zero_grad()
    for p, q, g in zip(a, b, grads):
        p.grad = g.clone()
        q.grad.add_(g)  # FlatAdam's gradients are views of one flat buffer; autograd accumulates into them
    oa.step()
    ob.step()


def _close(a, b):
    for p, q in zip(a, b):
        # elementwise arithmetic; the fused kernel's vector body and scalar tail may round an entry differently
        torch.testing.assert_close(p, q, atol=1e-7, rtol=1e-6)


def test_flat_adam_steps_like_torch_adam_and_keeps_the_parameters():
    a, b = _params(), _params()
    ids = [id(p) for p in b]
    oa, ob = torch.optim.Adam(a, lr=1e-2, fused=True), FlatAdam(b, lr=1e-2)
    assert [id(p) for p in b] == ids and [p.shape for p in b] == [torch.Size(s) for s in SHAPES]
    assert len({p.untyped_storage().data_ptr() for p in b}) == 1  # one flat buffer
    for k in range(6):
        _step_both(a, oa, b, ob, k)
    _close(a, b)
    assert {int(s["step"]) for s in ob.state.values()} == {6} and len(ob.state) == len(b)


def test_flat_adam_gradients_accumulate_in_place_through_autograd():
    (p,) = _params()[:1]
    opt = FlatAdam([p, torch.nn.Parameter(torch.zeros(2))], lr=0.1)
    grad_view = p.grad
    (p * 2.0).sum().backward()
    (p * 3.0).sum().backward()
    assert p.grad is grad_view and torch.all(p.grad == 5.0)
    opt.zero_grad(set_to_none=True)
    assert p.grad is grad_view and torch.all(p.grad == 0.0)


def test_flat_adam_state_dict_is_torch_adams_and_loads_both_ways():
    a, b = _params(), _params()
    oa, ob = torch.optim.Adam(a, lr=1e-2, fused=True), FlatAdam(b, lr=1e-2)
    for k in range(3):
        _step_both(a, oa, b, ob, k)
    sa, sb = oa.state_dict(), ob.state_dict()
    assert sb["param_groups"] == sa["param_groups"]
    assert sa["state"].keys() == sb["state"].keys()
    for i in sa["state"]:
        assert sa["state"][i].keys() == sb["state"][i].keys()
        for key in sa["state"][i]:
            torch.testing.assert_close(sb["state"][i][key], sa["state"][i][key], atol=1e-9, rtol=1e-6)
    # torch Adam's checkpoint into a FlatAdam, and a FlatAdam's into torch Adam: both continue alike
    c, d = _params(), _params()
    with torch.no_grad():
        for x, y, z in zip(c, d, a):
            x.copy_(z)
            y.copy_(z)
    oc = FlatAdam(c, lr=1e-2)
    oc.load_state_dict(copy.deepcopy(sa))
    od = torch.optim.Adam(d, lr=1e-2, fused=True)
    od.load_state_dict(copy.deepcopy(oc.state_dict()))
    for k in range(3, 5):
        _step_both(a, oa, c, oc, k)
        torch.manual_seed(k)
        od.zero_grad()
        for p in d:
            p.grad = torch.randn_like(p)
        od.step()
    _close(a, c)
    _close(a, d)


def test_flat_adam_state_dict_follows_the_live_state():
    a, b = _params(), _params()
    oa, ob = torch.optim.Adam(a, lr=1e-2, fused=True), FlatAdam(b, lr=1e-2)
    _step_both(a, oa, b, ob, 0)
    first = ob.state_dict()  # a checkpoint (as torch's, its moments are live references), then training goes on
    _step_both(a, oa, b, ob, 1)
    second = ob.state_dict()
    assert float(first["state"][0]["step"]) == 1 and float(second["state"][0]["step"]) == 2
    c = _params()
    oc = FlatAdam(c, lr=1e-2)
    oc.load_state_dict(second)
    assert float(oc.state_dict()["state"][4]["step"]) == 2


def test_flat_adam_refuses_a_partial_state():
    a, b = _params(), _params()
    oa = torch.optim.Adam(a, lr=1e-2, fused=True)
    for p in a[:2]:
        p.grad = torch.ones_like(p)
    oa.step()  # only two parameters have state
    with pytest.raises(ValueError, match="only some parameters"):
        FlatAdam(b, lr=1e-2).load_state_dict(oa.state_dict())
