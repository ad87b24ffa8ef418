"""The baselines' pluggable pieces, registered in the learner's tables (spec 5, 6, 8).

* critics ``padded_joint`` (Mac-NIACC, MAPPO: one critic over the padded joint
  macro-observations) and ``padded_per_agent`` (Mac-IAICC: one such critic per agent);
* return targets ``nstep`` (n-step macro return over joint segments: ACAC-Vanilla,
  Mac-NIACC) and ``nstep_own`` (each agent's n-step return over its own macro-actions:
  Mac-IAICC);
* actor losses ``vanilla`` (the baselines' policy gradient) and ``ppo_adv_norm`` (PPO with
  advantages standardised over the batch, as standard MAPPO does).

Importing this module registers the critics and return targets; the losses are registered
with their learner by :func:`macmarl.algorithms.factory.register_learner`.
"""

from __future__ import annotations

from typing import Any

import torch

from macmarl.algorithms.components import CRITICS, RETURN_TARGETS, ppo_loss
from macmarl.buffer import Batch
from macmarl.gae import own_nstep_return, segment_nstep_return
from macmarl.networks.padded_critic import PaddedJointCritic


def build_padded_joint(cfg: Any, n_agents: int, obs_dim: int, max_len: int) -> PaddedJointCritic:
    return PaddedJointCritic(1, n_agents, obs_dim, tuple(cfg.critic_mlp), cfg.critic_rnn,
                             use_popart=cfg.use_popart, popart_beta=cfg.popart_beta)


def build_padded_per_agent(cfg: Any, n_agents: int, obs_dim: int, max_len: int) -> PaddedJointCritic:
    return PaddedJointCritic(n_agents, n_agents, obs_dim, tuple(cfg.critic_mlp), cfg.critic_rnn,
                             use_popart=cfg.use_popart, popart_beta=cfg.popart_beta)


def nstep_target(batch: Batch, values: torch.Tensor, cfg: Any, gamma: float) -> tuple[torch.Tensor, torch.Tensor]:
    """Joint n-step macro return ``G [E, K]`` from raw values at ``l_0..l_K``; advantage ``G - V(l_k)``."""
    G = segment_nstep_return(batch.seg_reward, batch.seg_len, values, batch.terminated, batch.seg_valid,
                             gamma, cfg.n_step_td)
    return (G - values[:, :-1]) * batch.seg_valid.to(G.dtype), G


def own_sequence_terminal(batch: Batch) -> torch.Tensor:
    """``[N, E]``: the agent's last completed macro-action ended the terminated episode (no bootstrap)."""
    n_seg = batch.seg_valid.sum(dim=1)  # K_e
    episode_end = batch.point_time.gather(1, n_seg[:, None]).squeeze(1) - 1  # l_K: the step after the last
    n_own = batch.agent_valid.sum(dim=2)  # [N, E]
    last_end = batch.agent_end_step.gather(2, (n_own - 1).clamp(min=0)[..., None]).squeeze(-1)
    return batch.terminated[None] & (n_own > 0) & (last_end + 1 == episode_end[None])


def own_nstep_target(batch: Batch, values: torch.Tensor, cfg: Any, gamma: float) -> tuple[torch.Tensor, torch.Tensor]:
    """Per-agent n-step return over own macro-actions ``G [N, E, M]`` from per-agent raw values ``[N, E, P]``.

    Bootstraps read critic_i at the agent's next start (the joint point after the segment in
    which its macro-action ends); the advantage is ``G - V_i`` at the agent's own starts.
    """
    nxt = torch.gather(values, 2, (batch.agent_end_seg + 1) * batch.agent_valid)
    G = own_nstep_return(batch.agent_reward, batch.agent_len, nxt, own_sequence_terminal(batch),
                         batch.agent_valid, gamma, cfg.n_step_td)
    start_values = torch.gather(values, 2, batch.agent_seg)
    return (G - start_values) * batch.agent_valid.to(G.dtype), G


def vanilla_loss(logp: torch.Tensor, logp_old: torch.Tensor | None, adv: torch.Tensor, valid: torch.Tensor,
                 cfg: Any) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """``-sum_i mean_valid(logp * adv)``; the caller folds the ``gamma^t_end`` weights into ``adv``.

    Shapes ``[N, E, M]``; ``logp_old`` is unused (no ratio). Entropy weight is 0 in every
    published setting, so no entropy term.
    """
    vf = valid.to(logp.dtype)
    count = vf.sum(dim=(1, 2)).clamp(min=1.0)
    loss = -((logp * adv * vf).sum(dim=(1, 2)) / count).sum()
    return loss, {}


def ppo_adv_norm_loss(logp: torch.Tensor, logp_old: torch.Tensor, adv: torch.Tensor, valid: torch.Tensor,
                      cfg: Any) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """The clipped surrogate on advantages standardised over all valid entries of the batch."""
    vf = valid.to(adv.dtype)
    n = vf.sum().clamp(min=1.0)
    mean = (adv * vf).sum() / n
    std = ((((adv - mean) ** 2) * vf).sum() / n).sqrt()
    return ppo_loss(logp, logp_old, (adv - mean) / (std + 1e-8) * vf, valid, cfg)


CRITICS.update(padded_joint=build_padded_joint, padded_per_agent=build_padded_per_agent)
RETURN_TARGETS.update(nstep=nstep_target, nstep_own=own_nstep_target)
