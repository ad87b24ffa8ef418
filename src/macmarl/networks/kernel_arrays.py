"""Tensor <-> NumPy hand-over of the networks' numba kernels, with as few ATen calls as possible.

The kernels' outputs are allocated as NumPy arrays and wrapped with ``torch.from_numpy``
(one ATen call); each ``Tensor.numpy()`` costs four, a no-op ``Tensor.to`` one.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

import numpy as np
import torch

_TORCH = {np.dtype(np.float32): torch.float32, np.dtype(np.float64): torch.float64}
_TENSOR_OPS_ONLY = [False]


def uses_kernels(device: torch.device) -> bool:
    """Whether tensors on ``device`` go through the numba kernels (the CPU) or through the tensor-op
    path that every other device (CUDA) takes; :func:`tensor_op_path` sends the CPU there too."""
    return device.type == "cpu" and not _TENSOR_OPS_ONLY[0]


@contextlib.contextmanager
def tensor_op_path() -> Iterator[None]:
    """Run CPU tensors through the tensor-op path of other devices (tests of the CUDA code on a CPU)."""
    before = _TENSOR_OPS_ONLY[0]
    _TENSOR_OPS_ONLY[0] = True
    try:
        yield
    finally:
        _TENSOR_OPS_ONLY[0] = before


def compute_dtype(dtype: torch.dtype) -> torch.dtype:
    """The dtype the kernels and the tensor-op path compute a recurrence or attention core in:
    float64 stays float64, everything else (bf16 under autocast included) is float32."""
    return torch.float64 if dtype == torch.float64 else torch.float32


def kernel_array(t: torch.Tensor, dtype: torch.dtype | None = None) -> np.ndarray:
    """A contiguous NumPy view (or copy) of CPU tensor ``t`` in ``dtype`` (default: float64 stays
    float64, everything else, bf16 under autocast included, becomes float32)."""
    if dtype is None:
        dtype = compute_dtype(t.dtype)
    if t.dtype != dtype:
        t = t.to(dtype)
    if not t.is_contiguous():
        t = t.contiguous()
    return t.detach().numpy() if t.requires_grad else t.numpy()


def torch_dtype(a: np.ndarray) -> torch.dtype:
    return _TORCH[a.dtype]


def as_dtype(t: torch.Tensor, dtype: torch.dtype) -> torch.Tensor:
    """``t.to(dtype)`` without the ATen call when it already is."""
    return t if t.dtype == dtype else t.to(dtype)
