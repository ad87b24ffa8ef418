"""Per-agent layers with stacked weights: one batched matmul serves every agent at once.

Agents never share parameters, yet the hot path evaluates all of them together: weights
are stored as ``[N, in, out]`` and inputs as ``[N, rows, in]`` so one ``torch.baddbmm`` is
one layer for every agent. :class:`StackedGRU` is a hand-written GRU cell (PyTorch's gate
layout and initialisation) with a packed-sequence unroll for training.
"""

from __future__ import annotations

import math

import torch
from torch import nn

from macmarl.networks.gru_sequence import Packing, gru_unroll

LEAKY_GAIN = nn.init.calculate_gain("leaky_relu")  # sqrt(2 / (1 + 0.01^2)), the reference's hidden gain


def plain(p: torch.Tensor) -> torch.Tensor:
    """A plain-Tensor view of a parameter: ``baddbmm`` on ``nn.Parameter`` arguments takes a slow
    path (~4x slower for these small shapes); the view keeps the autograd link."""
    return p.view(p.shape)


class _FastParams(nn.Module):
    """Base of the stacked layers: ``tensors()`` gives plain tensors of the parameters.

    With gradients enabled they are views (autograd flows); without (collection) they are
    detached aliases cached per storage, which costs nothing per call. Parameters updated in
    place (optimisers, ``load_state_dict``) stay visible through the aliases.
    """

    _names: tuple[str, ...] = ()

    def __call__(self, *args: torch.Tensor) -> torch.Tensor:
        # Straight to forward: nn.Module.__call__'s hook handling was about half the cost of a
        # collection step (a dozen tiny layers per micro-step). Stacked layers take no hooks.
        return self.forward(*args)

    def tensors(self) -> tuple[torch.Tensor, ...]:
        store = self._parameters  # direct dict reads: nn.Module.__getattr__ is slow on the collection path
        params = tuple(store[n] for n in self._names)
        if torch.is_grad_enabled():
            return tuple(plain(p) for p in params)
        key = tuple((id(p), p.data_ptr()) for p in params)
        cache = self.__dict__.get("_alias_cache")
        if cache is None or cache[0] != key:
            cache = (key, tuple(p.detach() for p in params))
            self.__dict__["_alias_cache"] = cache
        return cache[1]


class StackedLinear(_FastParams):
    """``N`` independent linear layers; Xavier-uniform weights with ``gain``, zero biases."""

    _names = ("bias", "weight")

    def __init__(self, n: int, d_in: int, d_out: int, gain: float = 1.0):
        super().__init__()
        self.weight = nn.Parameter(torch.empty(n, d_in, d_out))
        self.bias = nn.Parameter(torch.zeros(n, 1, d_out))
        bound = gain * math.sqrt(6.0 / (d_in + d_out))
        nn.init.uniform_(self.weight, -bound, bound)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """``x``: ``[N, rows, d_in]`` -> ``[N, rows, d_out]``."""
        bias, weight = self.tensors()
        return torch.baddbmm(bias, x, weight)


class StackedLayerNorm(_FastParams):
    """``N`` independent LayerNorms over the last axis of ``[N, rows, d]``."""

    _names = ("bias", "weight")

    def __init__(self, n: int, d: int, eps: float = 1e-5):
        super().__init__()
        self.weight = nn.Parameter(torch.ones(n, 1, d))
        self.bias = nn.Parameter(torch.zeros(n, 1, d))
        self.eps = eps

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        bias, weight = self.tensors()
        return torch.addcmul(bias, torch.nn.functional.layer_norm(x, x.shape[-1:], eps=self.eps), weight)


class StackedGRU(_FastParams):
    """``N`` single-layer GRUs (gates r, z, n as in ``torch.nn.GRU``, same U(+-1/sqrt(H)) init)."""

    _names = ("b_ih", "w_ih", "b_hh", "w_hh")

    def __init__(self, n: int, d_in: int, hidden: int):
        super().__init__()
        bound = 1.0 / math.sqrt(hidden)
        self.w_ih = nn.Parameter(torch.empty(n, d_in, 3 * hidden).uniform_(-bound, bound))
        self.w_hh = nn.Parameter(torch.empty(n, hidden, 3 * hidden).uniform_(-bound, bound))
        self.b_ih = nn.Parameter(torch.empty(n, 1, 3 * hidden).uniform_(-bound, bound))
        self.b_hh = nn.Parameter(torch.empty(n, 1, 3 * hidden).uniform_(-bound, bound))
        self.hidden = hidden

    def _cell(self, gi_rz: torch.Tensor, gi_n: torch.Tensor, h: torch.Tensor, b_hh: torch.Tensor,
              w_hh: torch.Tensor) -> torch.Tensor:
        """One step from precomputed input gates ``x W_ih + b_ih`` (split into r|z and n parts)."""
        H = self.hidden
        gh = torch.baddbmm(b_hh, h, w_hh)
        r, z = torch.sigmoid(gi_rz + gh[..., : 2 * H]).chunk(2, dim=-1)
        n = torch.tanh(torch.addcmul(gi_n, r, gh[..., 2 * H:]))
        return torch.lerp(n, h, z)  # (1 - z) * n + z * h

    def step(self, x: torch.Tensor, h: torch.Tensor) -> torch.Tensor:
        """``x [N, rows, d_in]``, ``h [N, rows, H]`` -> new hidden ``[N, rows, H]``."""
        b_ih, w_ih, b_hh, w_hh = self.tensors()
        gi = torch.baddbmm(b_ih, x, w_ih)
        return self._cell(gi[..., : 2 * self.hidden], gi[..., 2 * self.hidden:], h, b_hh, w_hh)

    def unroll(self, x: torch.Tensor, packing: Packing) -> torch.Tensor:
        """Packed sequences ``x [N, S, d_in]`` (see :class:`Packing`), each from a zero state ->
        outputs ``[N, S, H]`` (zeros on rows no sequence covers).

        Same values as ``step`` applied along each sequence, to float rounding; one kernel
        call per pass, with a hand-written backward (:mod:`macmarl.networks.gru_sequence`).
        """
        b_ih, w_ih, b_hh, w_hh = self.tensors()
        return gru_unroll(torch.baddbmm(b_ih, x, w_ih), b_hh, w_hh, packing)


class StackedEncoder(nn.Module):
    """The per-agent trunk of actors and critic encoders: ``FC(m0) LReLU FC(m0) LReLU GRU(H)``."""

    def __init__(self, n: int, d_in: int, width: int, hidden: int):
        super().__init__()
        self.fc1 = StackedLinear(n, d_in, width, LEAKY_GAIN)
        self.fc2 = StackedLinear(n, width, width, LEAKY_GAIN)
        self.gru = StackedGRU(n, width, hidden)

    def features(self, x: torch.Tensor) -> torch.Tensor:
        """MLP part for ``[N, rows, d_in]``."""
        act = torch.nn.functional.leaky_relu
        return act(self.fc2(act(self.fc1(x))))

    def step(self, x: torch.Tensor, h: torch.Tensor) -> torch.Tensor:
        return self.gru.step(self.features(x), h)

    def unroll(self, x: torch.Tensor, packing: Packing) -> torch.Tensor:
        """Packed sequences ``[N, S, d_in]`` -> ``[N, S, H]``, each from a zero state."""
        return self.gru.unroll(self.features(x), packing)

    def unroll_padded(self, x: torch.Tensor) -> torch.Tensor:
        """Equal-length sequences ``[N, rows, T, d_in]`` -> ``[N, rows, T, H]``."""
        N, R, T, D = x.shape
        return self.unroll(x.reshape(N, R * T, D), Packing.padded(N, R, T)).reshape(N, R, T, -1)
