"""Pluggable pieces of the actor-critic learner: critic builders, return targets, actor losses."""

from __future__ import annotations

from typing import Any, Callable

import torch

from macmarl.buffer import Batch
from macmarl.gae import segment_gae
from macmarl.networks.critic import AgentCentricCritic


def build_agent_centric(cfg: Any, n_agents: int, obs_dim: int, max_len: int) -> AgentCentricCritic:
    return AgentCentricCritic(
        n_agents, obs_dim, tuple(cfg.critic_mlp), cfg.critic_rnn, max_len,
        time_emb=cfg.time_emb, time_emb_dim=cfg.time_emb_dim,
        use_attention=cfg.use_attention, n_heads=cfg.n_heads, dropout=cfg.attn_dropout,
        n_positions=cfg.attn_positions, value_head=cfg.value_head, use_popart=cfg.use_popart,
        popart_beta=cfg.popart_beta, duplicate=cfg.duplicate,
    )


def gae_target(batch: Batch, values: torch.Tensor, cfg: Any, gamma: float) -> tuple[torch.Tensor, torch.Tensor]:
    """Macro- or micro-level GAE (``cfg.lambda_mode``) from raw values at ``l_0..l_K``."""
    mode = getattr(cfg.lambda_mode, "value", cfg.lambda_mode)
    return segment_gae(batch.seg_reward, batch.seg_len, values, batch.terminated, batch.seg_valid,
                       gamma, cfg.gae_lambda, mode, cfg.faithful_last_target)


def ppo_loss(logp: torch.Tensor, logp_old: torch.Tensor, adv: torch.Tensor, valid: torch.Tensor,
             cfg: Any) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """Clipped surrogate per agent, averaged over its valid macro-actions, summed over agents.

    Shapes ``[N, E, M]``. Agents without a valid macro-action in the batch contribute 0.
    """
    vf = valid.to(logp.dtype)
    count = vf.sum(dim=(1, 2)).clamp(min=1.0)
    log_ratio = (logp - logp_old) * vf
    ratio = log_ratio.exp()
    c = cfg.clip_ratio
    surr = torch.minimum(ratio * adv, ratio.clamp(1 - c, 1 + c) * adv)
    loss = -((surr * vf).sum(dim=(1, 2)) / count).sum()
    with torch.no_grad():
        n = vf.sum().clamp(min=1.0)
        diag = {
            "approx_kl": (((ratio - 1) - log_ratio) * vf).sum() / n,
            "clipfrac": (((ratio - 1).abs() > c).to(vf.dtype) * vf).sum() / n,
        }
    return loss, diag


CRITICS: dict[str, Callable[..., torch.nn.Module]] = {"agent_centric": build_agent_centric}
RETURN_TARGETS: dict[str, Callable[..., tuple[torch.Tensor, torch.Tensor]]] = {"gae": gae_target}
# Actor losses by ``algo.loss``, filled with their learner by macmarl.algorithms.factory.register_learner.
LOSSES: dict[str, Callable[..., tuple[torch.Tensor, dict[str, torch.Tensor]]]] = {}


def lookup(table: dict[str, Any], key: str, what: str) -> Any:
    if key not in table:
        raise ValueError(f"unknown {what} {key!r}; choose one of {sorted(table)}")
    return table[key]
