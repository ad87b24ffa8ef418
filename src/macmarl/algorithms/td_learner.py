"""The baselines' update (spec 5, 6): ACAC-Vanilla, Mac-NIACC, Mac-IAICC on the ACAC learner's parts.

One :meth:`MacroTDLearner.update` is one iteration on the full batch, with no PPO, GAE or
PopArt and exactly one epoch (the reference hard-codes it; a set ``n_epochs`` is refused):

1. n-step macro return targets ``G`` bootstrapped from the target critic (``return_target``:
   ``nstep`` over joint segments, ``nstep_own`` over each agent's own macro-actions);
2. one critic step on the masked MSE ``(G - V)^2``;
3. advantages ``G - V_new`` from the *updated* critic, handed to each agent's macro-actions:
   at the joint segment where it starts (``advantage_at: start``, ACAC-Vanilla) or ends
   (``end``, Mac-NIACC's "naive" credit), or directly (``nstep_own``, Mac-IAICC);
4. one step of every actor on ``-mean(gamma^t_end * log pi_eps(a) * adv)``.

Actors, critics, target critic, optimisers and checkpointing are the PPO learner's.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import torch

from macmarl.algorithms.learner import ActorCriticLearner
from macmarl.buffer import Batch

ADVANTAGE_AT = ("start", "end")


def shifted_bootstrap_time(batch: Batch) -> Batch:
    """The reference Vanilla bootstrap pass's time indices (quirk 11): position ``j < K`` gets
    ``e_j + 1 = l_{j+1}`` instead of ``l_j + 1``; the last real position keeps ``l_K + 1``."""
    time = batch.point_time.clone()
    nxt = batch.point_time[:, 1:] - 1
    shift = batch.point_valid[:, 1:]
    time[:, :-1] = torch.where(shift, nxt, time[:, :-1])
    return dataclasses.replace(batch, point_time=time)


class MacroTDLearner(ActorCriticLearner):
    """n-step critic target, one critic step, advantage from the updated critic, discounted PG."""

    def __init__(self, cfg: Any, n_agents: int, obs_dim: int, n_actions: int, max_len: int, gamma: float,
                 precision: str = "fp32", device: str = "cpu"):
        if cfg.use_popart:
            raise ValueError(f"algo.loss={cfg.loss!r} trains without PopArt; set algo.use_popart=false")
        if cfg.return_target not in ("nstep", "nstep_own"):
            raise ValueError(f"algo.loss={cfg.loss!r} needs algo.return_target 'nstep' or 'nstep_own', "
                             f"got {cfg.return_target!r}")
        if cfg.advantage_at not in ADVANTAGE_AT:
            raise ValueError(f"algo.advantage_at must be one of {ADVANTAGE_AT}, got {cfg.advantage_at!r}")
        self.own = cfg.return_target == "nstep_own"
        if self.own != (cfg.critic == "padded_per_agent"):
            raise ValueError("algo.return_target='nstep_own' goes with one critic per agent "
                             f"(algo.critic='padded_per_agent') and only with it; got return_target="
                             f"{cfg.return_target!r}, critic={cfg.critic!r}")
        super().__init__(cfg, n_agents, obs_dim, n_actions, max_len, gamma, precision, device)

    def _predictions(self, batch: Batch, values: torch.Tensor) -> torch.Tensor:
        """Critic values where targets live: joint ``[E, K]`` at ``l_0..l_{K-1}``, or own ``[N, E, M]`` at starts."""
        if self.own:
            return torch.gather(values, 2, batch.agent_seg)
        return values[:, :-1]

    def _agent_advantages(self, batch: Batch, adv: torch.Tensor) -> torch.Tensor:
        if self.own:
            return adv
        seg = batch.agent_seg if self.cfg.advantage_at == "start" else batch.agent_end_seg
        return torch.gather(adv[None].expand(seg.shape[0], -1, -1), 2, seg)

    def update(self, batch: Batch, eps: float) -> dict[str, float]:
        cfg = self.cfg
        batch, critic_in, actor_in = self.prepare(batch)
        mask = batch.agent_valid if self.own else batch.seg_valid
        mf = mask.float()
        n_valid = mf.sum().clamp(min=1.0)
        with torch.no_grad():
            boot_in = self.critic.prepare(shifted_bootstrap_time(batch)) if cfg.faithful_bootstrap_time else critic_in
            raw = self.values(self.target_critic, boot_in, cfg.critic_dropout_always)
            _, target = self.return_target(batch, raw, cfg, self.gamma)
            target = target.float()
        values = self._predictions(batch, self.values(self.critic, critic_in, dropout=True))
        value_loss = (((target - values) ** 2) * mf).sum() / n_valid
        self._step(self.critic_opt, value_loss, self.critic.parameters())
        with torch.no_grad():
            # The reference recomputes the updated critic with dropout on (quirk 3).
            v_new = self._predictions(batch, self.values(self.critic, critic_in, cfg.critic_dropout_always))
            adv = (target - v_new) * mf
            weight = self.gamma ** batch.agent_end_step.to(torch.float32)
            agent_adv = self._agent_advantages(batch, adv) * weight
        logp, entropy = self.log_probs(actor_in, eps)
        policy_loss, diag = self.actor_loss(logp, None, agent_adv, batch.agent_valid, cfg)
        self._step(self.actor_opt, policy_loss, self.train_actor.parameters())
        self.publish_actor()
        av = batch.agent_valid.float()
        return {
            "value_loss": float(value_loss.detach()), "policy_loss": float(policy_loss.detach()),
            "entropy": float((entropy.detach() * av).sum() / av.sum().clamp(min=1.0)),
            **{k: float(v) for k, v in diag.items()},
        }
