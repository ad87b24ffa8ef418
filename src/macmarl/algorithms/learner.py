"""The actor-critic learner (ACAC = PPO with macro-level GAE; spec section 4).

One :meth:`ActorCriticLearner.update` is one iteration on a full batch of episodes:
bootstrap values from the target critic, advantages and targets once, PopArt update,
old log-probabilities, then ``n_epochs`` of (one critic step, one step of every actor).
All actors are stacked in one module with one Adam optimiser: their parameters are
disjoint and Adam is element-wise, so this equals one optimiser per actor.
"""

from __future__ import annotations

import copy
from types import SimpleNamespace
from typing import Any

import torch
from omegaconf import DictConfig, OmegaConf

from macmarl.algorithms.components import CRITICS, LOSSES, RETURN_TARGETS, lookup
from macmarl.buffer import Batch
from macmarl.networks.actor import StackedActor, mixed_log_probs


def plain_config(cfg: Any) -> Any:
    """A plain-attribute copy of an ``algo`` DictConfig: OmegaConf attribute access costs ~80 us,
    and the update reads the config hundreds of times per iteration."""
    if isinstance(cfg, DictConfig):
        return SimpleNamespace(**OmegaConf.to_container(cfg, resolve=True))
    return cfg


def make_adam(params, lr: float) -> torch.optim.Adam:
    """Adam with the fused CPU kernel where this torch has one (2.4+; ~2.5x faster step), else foreach."""
    params = list(params)
    try:
        return torch.optim.Adam(params, lr=lr, fused=True)
    except (RuntimeError, TypeError, ValueError):
        return torch.optim.Adam(params, lr=lr, foreach=True)


class ActorCriticLearner:
    """Actors, critic, target critic and their optimisers for one env shape."""

    def __init__(self, cfg: Any, n_agents: int, obs_dim: int, n_actions: int, max_len: int, gamma: float):
        cfg = plain_config(cfg)
        if cfg.n_minibatch != 1:
            raise ValueError(f"algo.n_minibatch={cfg.n_minibatch}: only full-batch updates (1) are implemented")
        if cfg.n_epochs < 1:
            raise ValueError(f"algo.n_epochs must be >= 1, got {cfg.n_epochs}")
        if cfg.time_emb_actor and not cfg.time_emb:
            # The reference launcher forces time_emb on whenever time_emb_actor is set (spec 3.1).
            cfg.time_emb = True
        self.cfg, self.gamma = cfg, gamma
        self.actor = StackedActor(n_agents, obs_dim, n_actions, tuple(cfg.actor_mlp), cfg.actor_rnn, max_len,
                                  time_emb=cfg.time_emb_actor, time_emb_dim=cfg.time_emb_dim,
                                  layer_norm=cfg.use_actor_ln)
        self.critic = lookup(CRITICS, cfg.critic, "algo.critic")(cfg, n_agents, obs_dim, max_len)
        self.target_critic = copy.deepcopy(self.critic)
        self.return_target = lookup(RETURN_TARGETS, cfg.return_target, "algo.return_target")
        self.actor_loss = lookup(LOSSES, cfg.loss, "algo.loss")
        self.actor_opt = make_adam(self.actor.parameters(), cfg.a_lr)
        self.critic_opt = make_adam(self.critic.parameters(), cfg.c_lr)

    def sync_target(self) -> None:
        """Hard copy of the online critic (PopArt statistics included) into the target critic."""
        self.target_critic.load_state_dict(self.critic.state_dict())

    def log_probs(self, batch: Batch, eps: float) -> tuple[torch.Tensor, torch.Tensor]:
        """``(log pi_eps(a) [N, E, M], entropy of pi_eps [N, E, M])`` over each agent's own sequence."""
        logits = self.actor.sequence(batch.agent_obs, batch.agent_time)
        logp_all = mixed_log_probs(logits, eps, batch.agent_mask)
        logp = logp_all.gather(-1, batch.agent_action[..., None]).squeeze(-1)
        entropy = -(logp_all.exp() * logp_all).sum(-1)
        return logp, entropy

    def _step(self, opt: torch.optim.Optimizer, loss: torch.Tensor, params) -> None:
        opt.zero_grad(set_to_none=True)
        loss.backward()
        if self.cfg.grad_clip_norm > 0:
            torch.nn.utils.clip_grad_norm_(params, self.cfg.grad_clip_norm)
        opt.step()

    def update(self, batch: Batch, eps: float) -> dict[str, float]:
        cfg = self.cfg
        index = self.critic.prepare(batch)
        popart = self.critic.popart
        valid = batch.seg_valid
        with torch.no_grad():
            # The reference denormalises target outputs with the online statistics (quirk 4).
            raw = popart.denormalize(self.target_critic(batch, index, dropout=cfg.critic_dropout_always))
            adv, target = self.return_target(batch, raw, cfg, self.gamma)
            popart.update(target[valid])
            target = popart.normalize(target).float()
            adv = adv.float()
            agent_adv = torch.gather(adv[None].expand(batch.agent_seg.shape[0], -1, -1), 2, batch.agent_seg)
        vf = valid.float()
        n_valid = vf.sum().clamp(min=1.0)
        stats: dict[str, float] = {}
        logp_old = None
        for _ in range(cfg.n_epochs):
            values = self.critic(batch, index, dropout=True)[:, :-1]
            value_loss = (((target - values) ** 2) * vf).sum() / n_valid
            self._step(self.critic_opt, value_loss, self.critic.parameters())
            logp, entropy = self.log_probs(batch, eps)
            if logp_old is None:
                # The actors have not moved yet: the first epoch's log-probs are the old ones.
                logp_old = logp.detach()
            policy_loss, diag = self.actor_loss(logp, logp_old, agent_adv, batch.agent_valid, cfg)
            av = batch.agent_valid.float()
            actor_loss = policy_loss
            if cfg.ent_coef:
                # Per agent mean over its macro-actions, summed over agents (as the surrogate).
                agent_entropy = (entropy * av).sum(dim=(1, 2)) / av.sum(dim=(1, 2)).clamp(min=1.0)
                actor_loss = policy_loss - cfg.ent_coef * agent_entropy.sum()
            self._step(self.actor_opt, actor_loss, self.actor.parameters())
            stats = {
                "value_loss": float(value_loss.detach()), "policy_loss": float(policy_loss.detach()),
                "entropy": float((entropy.detach() * av).sum() / av.sum().clamp(min=1.0)),
                **{k: float(v) for k, v in diag.items()},
            }
        stats["adv_mean"] = float((adv * vf).sum() / n_valid)
        return stats

    # ------------------------------------------------------------------ checkpointing
    def state_dict(self) -> dict:
        return {"actor": self.actor.state_dict(), "critic": self.critic.state_dict(),
                "target_critic": self.target_critic.state_dict(), "actor_opt": self.actor_opt.state_dict(),
                "critic_opt": self.critic_opt.state_dict()}

    def load_state_dict(self, state: dict) -> None:
        self.actor.load_state_dict(state["actor"])
        self.critic.load_state_dict(state["critic"])
        self.target_critic.load_state_dict(state["target_critic"])
        self.actor_opt.load_state_dict(state["actor_opt"])
        self.critic_opt.load_state_dict(state["critic_opt"])
