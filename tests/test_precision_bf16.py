"""``train.precision=bf16`` means one computation on every device.

The CPU runs the GRU recurrence and the attention core in numba kernels that upcast to float32;
a CUDA run takes the tensor-op path (``tensor_op_path`` sends the CPU there). Under bf16 autocast
both must compute the same ops in the same dtypes: the large products (the linear maps) in bf16,
the recurrence, its backward and the attention core in float32, the value head, the actors, the
weights and their gradients in float32. The CPU's autocast emulates bf16 where it has no bf16
units, so ``check_precision``, which refuses bf16 there, is patched.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch
from test_device_clean import _learner

from macmarl.algorithms import learner as learner_module
from macmarl.networks import attention, attention_kernels, gru_kernels, gru_sequence
from macmarl.networks.kernel_arrays import tensor_op_path

NUMPY_TO_TORCH = {np.dtype(np.float32): torch.float32, np.dtype(np.float64): torch.float64}


def _spy(monkeypatch, module, name: str, seen: set, dtypes_of):
    original = getattr(module, name)

    def spied(*args, **kwargs):
        seen.update(dtypes_of(*args))
        return original(*args, **kwargs)

    monkeypatch.setattr(module, name, spied)


def _dtype(x) -> torch.dtype:
    return NUMPY_TO_TORCH[x.dtype] if isinstance(x, np.ndarray) else x.dtype


def _dtypes_of_one_update(monkeypatch, tensor_ops: bool, device: str = "cpu") -> dict[str, object]:
    """The dtypes one bf16 update computes in: every module's output (by name), the GRU recurrence
    (forward and backward), the attention core, and the parameters' gradients."""
    monkeypatch.setattr(learner_module, "check_precision", lambda precision, device: None)
    learner, batch = _learner("ovcA7", "acac", precision="bf16", device=device)
    rec: dict[str, object] = {"modules": {}, "recurrence": set(), "recurrence_backward": set(), "attention": set()}
    if tensor_ops:  # what TensorOpUnroll and attention_core compute on
        _spy(monkeypatch, gru_sequence, "_steps", rec["recurrence"], lambda gi, b, w, save: map(_dtype, (gi, b, w)))
        _spy(monkeypatch, attention, "attend", rec["attention"], lambda q, k, v, mask: map(_dtype, (q, k, v)))
    else:  # what the numba kernels are handed
        _spy(monkeypatch, gru_kernels, "gru_forward", rec["recurrence"], lambda x, w, b, *rest: map(_dtype, (x, w, b)))
        _spy(monkeypatch, attention_kernels, "attention_forward", rec["attention"], lambda x, *rest: [_dtype(x)])
    original_backward = (gru_sequence.TensorOpUnroll if tensor_ops else gru_sequence.KernelUnroll).backward

    def backward(ctx, d_out):
        grads = original_backward(ctx, d_out)
        rec["recurrence_backward"].update(_dtype(a) for a in (ctx.saved_tensors if tensor_ops else ctx.arrays))
        return grads

    cls = gru_sequence.TensorOpUnroll if tensor_ops else gru_sequence.KernelUnroll
    monkeypatch.setattr(cls, "backward", staticmethod(backward))
    hooks = []
    for prefix, net in (("critic", learner.critic), ("actor", learner.train_actor)):
        for name, module in net.named_modules():
            def hook(m, i, out, key=f"{prefix}.{name}"):
                if isinstance(out, torch.Tensor):
                    rec["modules"].setdefault(key, set()).add(out.dtype)
            hooks.append(module.register_forward_hook(hook))
    try:
        with tensor_op_path() if tensor_ops else torch.enable_grad():
            learner.update(batch, 0.5)
    finally:
        for h in hooks:
            h.remove()
    rec["grads"] = {p.grad.dtype for net in (learner.critic, learner.train_actor) for p in net.parameters()}
    rec["devices"] = {p.device.type for p in learner.critic.parameters()}
    return rec


def test_bf16_computes_in_the_same_dtypes_on_the_tensor_op_path_as_in_the_kernels():
    with pytest.MonkeyPatch.context() as mp:
        cpu = _dtypes_of_one_update(mp, tensor_ops=False)
    with pytest.MonkeyPatch.context() as mp:
        cuda = _dtypes_of_one_update(mp, tensor_ops=True)
    assert cuda["modules"] == cpu["modules"]
    for key in ("recurrence", "recurrence_backward", "attention", "grads"):
        assert cuda[key] == cpu[key] == {torch.float32}, key
    bf16 = {name for name, dtypes in cpu["modules"].items() if torch.bfloat16 in dtypes}
    # the attention block's linear maps are the large products; the value head and the actors stay float32
    assert {"critic.attention.qkv", "critic.attention.fc", "critic.attention.mlp_proj"} <= bf16
    assert not any(name.startswith(("actor.", "critic.popart")) for name in bf16)
