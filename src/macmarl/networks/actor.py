"""Per-agent recurrent actors (spec 3.2), all agents evaluated in one batched call.

``obs (+ PE[time]) -> FC m0 -> LReLU -> FC m0 -> LReLU -> GRU -> FC m1 -> LReLU -> [LayerNorm]
-> FC |A|``. The exploration policy is the epsilon-mixture ``(1 - eps) softmax(z) + eps / |A|``
(over available actions), used for sampling and inside the PPO log-probabilities.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import nn

from macmarl.buffer import Batch
from macmarl.networks.gru_sequence import Packing
from macmarl.networks.stacked import LEAKY_GAIN, StackedEncoder, StackedLayerNorm, StackedLinear
from macmarl.networks.time_embedding import SinusoidalTimeEmbedding

MASKED_LOGIT = -1e30


def mixed_log_probs(logits: torch.Tensor, eps: float, mask: torch.Tensor | None = None) -> torch.Tensor:
    """``log((1 - eps) softmax(z) + eps / |A_avail|)`` as a logsumexp.

    Unavailable actions get a huge negative finite value (not -inf, which would turn
    gradients into NaN); at ``eps = 1`` the result is exactly uniform with zero gradient.
    """
    if not 0.0 <= eps <= 1.0:
        raise ValueError(f"exploration eps must lie in [0, 1], got {eps}")
    if mask is not None:
        logits = logits.masked_fill(~mask, MASKED_LOGIT)
    logp = torch.log_softmax(logits, dim=-1)
    if eps == 0.0:
        return logp
    if mask is None:
        uniform = torch.full_like(logp, math.log(eps / logits.shape[-1]))
    else:
        n_avail = mask.sum(-1, keepdim=True).clamp(min=1).to(logp.dtype)
        uniform = torch.log(eps / n_avail).expand_as(logp).masked_fill(~mask, MASKED_LOGIT)
    keep = math.log1p(-eps) if eps < 1.0 else float("-inf")
    return torch.logaddexp(logp + keep, uniform)


def mixed_probs(logits: torch.Tensor, eps: float, mask: torch.Tensor | None = None) -> torch.Tensor:
    """``(1 - eps) softmax(z) + eps / |A_avail|``: the probabilities of :func:`mixed_log_probs`.

    The torch reference of what the fused actor (:mod:`macmarl.networks.fused_actor`) samples from,
    which tests and ``benchmarks/fused_actor.py`` check it against; a row with no available action
    is uniform over all actions, as the kernel draws it.
    """
    if mask is None:
        return torch.softmax(logits, dim=-1).mul_(1.0 - eps).add_(eps / logits.shape[-1])
    return torch.where(~mask.any(-1, keepdim=True), 1.0 / logits.shape[-1], mixed_log_probs(logits, eps, mask).exp())


class StackedActor(nn.Module):
    """``N`` actors with stacked weights; ``step`` for collection, ``prepare`` + ``packed_logits`` for training."""

    def __init__(self, n_agents: int, obs_dim: int, n_actions: int, mlp: tuple[int, int], rnn: int,
                 max_len: int, time_emb: bool = True, time_emb_dim: int = 2, layer_norm: bool = True,
                 out_gain: float = 1.0):
        super().__init__()
        m0, m1 = int(mlp[0]), int(mlp[1])
        self.n_agents, self.n_actions, self.hidden = n_agents, n_actions, rnn
        self.time_emb = SinusoidalTimeEmbedding(max_len, time_emb_dim) if time_emb else None
        d_in = obs_dim + (time_emb_dim if time_emb else 0)
        self.encoder = StackedEncoder(n_agents, d_in, m0, rnn)
        self.fc3 = StackedLinear(n_agents, rnn, m1, LEAKY_GAIN)
        self.norm = StackedLayerNorm(n_agents, m1) if layer_norm else None
        self.out = StackedLinear(n_agents, m1, n_actions, out_gain)

    def _inputs(self, obs: torch.Tensor, time: torch.Tensor, checked: bool = True) -> torch.Tensor:
        if self.time_emb is None:
            return obs
        return torch.cat([obs, self.time_emb.forward(time, checked)], dim=-1)  # no hooks: the collection hot path

    def _head(self, y: torch.Tensor) -> torch.Tensor:
        y = torch.nn.functional.leaky_relu(self.fc3(y))
        if self.norm is not None:
            y = self.norm(y)
        return self.out(y)

    def initial_state(self, rows: int) -> torch.Tensor:
        return torch.zeros(self.n_agents, rows, self.hidden)

    def step(self, obs: torch.Tensor, time: torch.Tensor, h: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``obs [N, B, D]``, ``time [N, B]``, ``h [N, B, H]`` -> ``(logits [N, B, A], new h)``.

        The hot path: ``time`` must lie below ``max_len + 5`` (the runner's step counter does).
        """
        h_new = self.encoder.step(self._inputs(obs, time, checked=False), h)
        return self._head(h_new), h_new

    def sequence(self, obs: torch.Tensor, time: torch.Tensor) -> torch.Tensor:
        """Each agent's own macro-observation sequence ``[N, E, M, D]`` -> logits ``[N, E, M, A]``."""
        N, E, M, _ = obs.shape
        y = self.encoder.unroll_padded(self._inputs(obs, time))
        return self._head(y.reshape(N, E * M, -1)).reshape(N, E, M, -1)

    def prepare(self, batch: Batch) -> ActorInputs:
        """Pack every agent's completed macro-actions (inputs, actions, masks) once per update."""
        sel = batch.agent_valid  # [N, E, M], a prefix of each own sequence
        packing, flat = Packing.of_mask(sel)
        N, S = sel.shape[0], packing.rows
        x = self._inputs(batch.agent_obs[sel], batch.agent_time[sel])
        packed = x.new_zeros(N * S, x.shape[-1])
        packed[flat] = x
        action = batch.agent_action.new_zeros(N * S)
        action[flat] = batch.agent_action[sel]
        mask = None
        if batch.agent_mask is not None:
            mask = batch.agent_mask.new_ones(N * S, batch.agent_mask.shape[-1])
            mask[flat] = batch.agent_mask[sel]
            mask = mask.view(N, S, -1)
        unpack = torch.full(sel.shape, N * S, dtype=torch.int64, device=sel.device)
        unpack[sel] = flat
        return ActorInputs(packed.view(N, S, -1), packing, action.view(N, S), mask, unpack)

    def packed_logits(self, inputs: ActorInputs) -> torch.Tensor:
        """Logits ``[N, S, A]`` at every packed row of :meth:`prepare`'s inputs."""
        return self._head(self.encoder.unroll(inputs.x, inputs.packing))


@dataclass
class ActorInputs:
    """Each agent's completed macro-actions of a batch, packed (see :class:`Packing`)."""

    x: torch.Tensor  # [N, S, d_in] observation (+ time embedding) at each start
    packing: Packing  # agent i's sequence e: its macro-actions of episode e
    action: torch.Tensor  # [N, S] int64 (0 on rows no sequence covers)
    mask: torch.Tensor | None  # [N, S, A] bool available actions (all on uncovered rows), or None
    unpack: torch.Tensor  # [N, E, M] row of each macro-action in the flattened [N * S] rows, N * S on padding

    def unpacked(self, v: torch.Tensor) -> torch.Tensor:
        """Per-row values ``[N, S]`` -> ``[N, E, M]`` (0 on padding)."""
        return torch.cat([v.reshape(-1), v.new_zeros(1)])[self.unpack]
