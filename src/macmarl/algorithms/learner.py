"""The actor-critic learner (ACAC = PPO with macro-level GAE; spec section 4).

One :meth:`ActorCriticLearner.update` is one iteration on a full batch of episodes:
bootstrap values from the target critic, advantages and targets once, PopArt update,
old log-probabilities, then ``n_epochs`` of (one critic step, one step of every actor).
All actors are stacked in one module with one Adam optimiser: their parameters are
disjoint and Adam is element-wise, so this equals one optimiser per actor. Everything the
epochs share (packed encoder inputs, time embeddings, token and action indices) is built
once per update by the networks' ``prepare``.
"""

from __future__ import annotations

import copy
import dataclasses
from types import SimpleNamespace
from typing import Any

import torch
from omegaconf import DictConfig

from macmarl.algorithms.components import CRITICS, LOSSES, RETURN_TARGETS, lookup
from macmarl.algorithms.flat_adam import FlatAdam, flatten_parameters
from macmarl.algorithms.precision import autocast, check_precision, resolve_device
from macmarl.buffer import Batch
from macmarl.config import plain_config
from macmarl.networks.actor import ActorInputs, StackedActor, mixed_log_probs
from macmarl.networks.kernel_arrays import uses_kernels


def attribute_config(cfg: Any) -> Any:
    """An ``algo`` DictConfig as plain attributes (:func:`macmarl.config.plain_config` in a namespace):
    OmegaConf attribute access costs ~80 us, and the update reads the config hundreds of times per iteration."""
    if isinstance(cfg, DictConfig):
        return SimpleNamespace(**plain_config(cfg))
    return cfg


def make_adam(params, lr: float) -> torch.optim.Adam:
    """Adam as one fused step over a flat buffer (:class:`FlatAdam`, with torch's fused kernel:
    torch 2.4+ on the CPU), else torch's foreach Adam; both save ``torch.optim.Adam``'s state format."""
    params = list(params)
    try:
        return FlatAdam(params, lr=lr)
    except (RuntimeError, TypeError, ValueError):
        return torch.optim.Adam(params, lr=lr, foreach=True)


def batch_to(batch: Batch, device: torch.device, pin: bool | None = None) -> Batch:
    """``batch`` with every tensor on ``device`` (itself when already there); with ``pin`` (default:
    to CUDA) through pinned memory with ``non_blocking`` copies, so the host does not wait for them."""
    if batch.point_obs.device == device:
        return batch
    pin = device.type == "cuda" if pin is None else pin
    moved = {f.name: getattr(batch, f.name) for f in dataclasses.fields(batch)}
    return Batch(**{k: (v.pin_memory() if pin else v).to(device, non_blocking=pin) if isinstance(v, torch.Tensor)
                    else v for k, v in moved.items()})


def trains_collection_actor(device: torch.device) -> bool:
    """Whether a learner on ``device`` trains the collection actor itself (the CPU), or a copy
    that ``publish_actor`` writes back (any other device; tests patch this to run that path on a CPU)."""
    return device.type == "cpu"


class ActorCriticLearner:
    """Actors, critic, target critic and their optimisers for one env shape.

    ``actor`` is the CPU module that collection samples from; with ``device`` other than
    the CPU the learner trains a copy there and writes its weights back into ``actor``
    after every update.
    """

    def __init__(self, cfg: Any, n_agents: int, obs_dim: int, n_actions: int, max_len: int, gamma: float,
                 precision: str = "fp32", device: str = "cpu"):
        cfg = attribute_config(cfg)
        if cfg.n_minibatch != 1:
            raise ValueError(f"algo.n_minibatch={cfg.n_minibatch}: only full-batch updates (1) are implemented")
        if cfg.n_epochs < 1:
            raise ValueError(f"algo.n_epochs must be >= 1, got {cfg.n_epochs}")
        if cfg.entropy_of not in ("mixture", "softmax"):
            raise ValueError(f"algo.entropy_of={cfg.entropy_of!r}: expected 'mixture' or 'softmax'")
        self.device = resolve_device(device)
        check_precision(precision, self.device)
        self.cfg, self.gamma, self.precision = cfg, gamma, precision
        self.actor = StackedActor(n_agents, obs_dim, n_actions, tuple(cfg.actor_mlp), cfg.actor_rnn, max_len,
                                  time_emb=cfg.time_emb_actor, time_emb_dim=cfg.time_emb_dim,
                                  layer_norm=cfg.use_actor_ln, out_gain=cfg.actor_out_gain)
        shared = trains_collection_actor(self.device)
        self.train_actor = self.actor if shared else copy.deepcopy(self.actor).to(self.device)
        self.critic = lookup(CRITICS, cfg.critic, "algo.critic")(cfg, n_agents, obs_dim, max_len).to(self.device)
        self.target_critic = copy.deepcopy(self.critic)
        self.return_target = lookup(RETURN_TARGETS, cfg.return_target, "algo.return_target")
        self.actor_loss = lookup(LOSSES, cfg.loss, "algo.loss")
        self.actor_opt = make_adam(self.train_actor.parameters(), cfg.a_lr)
        self.critic_opt = make_adam(self.critic.parameters(), cfg.c_lr)
        # the collection actor as one flat (pinned) buffer: publish_actor is then one copy
        self._actor_flat = None if shared else flatten_parameters(self.actor.parameters(),
                                                                  pin_memory=self.device.type == "cuda")

    def sync_target(self) -> None:
        """Hard copy of the online critic (PopArt statistics included) into the target critic."""
        self.target_critic.load_state_dict(self.critic.state_dict())

    def autocast(self):
        """The context of every critic pass (``train.precision``)."""
        return autocast(self.precision, self.device)

    def prepare(self, batch: Batch) -> tuple[Batch, Any, ActorInputs]:
        """The batch on the learner's device and what the critics and actors read of it, once per update."""
        batch = batch_to(batch, self.device)
        critic_in, actor_in = self.critic.prepare(batch), self.train_actor.prepare(batch)
        if not uses_kernels(self.device):  # the tensor-op unroll's index tensors, built before the epochs
            for packing in (critic_in.packing, actor_in.packing):
                packing.pad_index(self.device)
        return batch, critic_in, actor_in

    def log_probs(self, inputs: ActorInputs, eps: float) -> tuple[torch.Tensor, torch.Tensor]:
        """``(log pi_eps(a) [N, E, M], entropy [N, E, M])`` over each agent's own sequence: the entropy
        of pi_eps, or of the actor's own softmax (pi at eps = 0) with ``algo.entropy_of=softmax``.

        Always float32: under bf16 the log-probabilities of an actor that one Adam step moved
        change by rounding as much as by the step (measured on ovcA7: ~3e-3 mean, 2e-2 max,
        against a clip range of 0.01), which would swamp the PPO ratio.
        """
        logits = self.train_actor.packed_logits(inputs)
        logp_all = mixed_log_probs(logits, eps, inputs.mask)
        logp = logp_all.gather(-1, inputs.action[..., None]).squeeze(-1)
        own = logp_all if self.cfg.entropy_of == "mixture" or eps == 0.0 else mixed_log_probs(logits, 0.0, inputs.mask)
        entropy = -(own.exp() * own).sum(-1)
        return inputs.unpacked(logp), inputs.unpacked(entropy)

    def values(self, critic: torch.nn.Module, inputs: Any, dropout: bool) -> torch.Tensor:
        """A critic pass: under ``train.precision=bf16`` its matrix products run in bf16 (the GRU
        recurrence and the PopArt head stay float32); values are float32."""
        with self.autocast():
            return critic(inputs, dropout=dropout)

    def _step(self, opt: torch.optim.Optimizer, loss: torch.Tensor, params) -> None:
        opt.zero_grad(set_to_none=True)
        loss.backward()
        if self.cfg.grad_clip_norm > 0:
            torch.nn.utils.clip_grad_norm_(params, self.cfg.grad_clip_norm)
        opt.step()

    def publish_actor(self) -> None:
        """Copy the trained actor's weights into the collection actor (a no-op on the CPU): one
        copy of the optimiser's flat buffer into the collection actor's (both in parameter order)."""
        if self._actor_flat is None:
            return
        with torch.no_grad():
            opt_flat = getattr(self.actor_opt, "flat", None)
            src = opt_flat if opt_flat is not None else torch.cat([p.reshape(-1) for p in self.train_actor.parameters()])
            self._actor_flat.copy_(src.detach())

    def update(self, batch: Batch, eps: float) -> dict[str, float]:
        cfg = self.cfg
        batch, critic_in, actor_in = self.prepare(batch)
        popart = self.critic.popart
        valid = batch.seg_valid
        with torch.no_grad():
            # The reference denormalises target outputs with the online statistics (quirk 4).
            raw = popart.denormalize(self.values(self.target_critic, critic_in, cfg.critic_dropout_always))
            adv, target = self.return_target(batch, raw, cfg, self.gamma)
            popart.update(target[valid])
            target = popart.normalize(target).float()
            adv = adv.float()
            agent_adv = torch.gather(adv[None].expand(batch.agent_seg.shape[0], -1, -1), 2, batch.agent_seg)
        vf = valid.float()
        n_valid = vf.sum().clamp(min=1.0)
        av = batch.agent_valid.float()
        n_agent_valid = av.sum().clamp(min=1.0)
        logp_old = None
        for _ in range(cfg.n_epochs):
            values = self.values(self.critic, critic_in, dropout=True)[:, :-1]
            value_loss = (((target - values) ** 2) * vf).sum() / n_valid
            self._step(self.critic_opt, value_loss, self.critic.parameters())
            logp, entropy = self.log_probs(actor_in, eps)
            if logp_old is None:
                # The actors have not moved yet: the first epoch's log-probs are the old ones.
                logp_old = logp.detach()
            policy_loss, diag = self.actor_loss(logp, logp_old, agent_adv, batch.agent_valid, cfg)
            actor_loss = policy_loss
            if cfg.ent_coef:
                # Per agent mean over its macro-actions, summed over agents (as the surrogate).
                agent_entropy = (entropy * av).sum(dim=(1, 2)) / av.sum(dim=(1, 2)).clamp(min=1.0)
                actor_loss = policy_loss - cfg.ent_coef * agent_entropy.sum()
            self._step(self.actor_opt, actor_loss, self.train_actor.parameters())
        self.publish_actor()
        # the last epoch's losses, read once the epochs are done (no host sync inside an epoch)
        return {
            "value_loss": float(value_loss.detach()), "policy_loss": float(policy_loss.detach()),
            "entropy": float((entropy.detach() * av).sum() / n_agent_valid),
            **{k: float(v) for k, v in diag.items()},
        }

    # ------------------------------------------------------------------ checkpointing
    def state_dict(self) -> dict:
        return {"actor": self.train_actor.state_dict(), "critic": self.critic.state_dict(),
                "target_critic": self.target_critic.state_dict(), "actor_opt": self.actor_opt.state_dict(),
                "critic_opt": self.critic_opt.state_dict()}

    def load_state_dict(self, state: dict) -> None:
        """Load a :meth:`state_dict`, whichever device its tensors are on (they are copied to this learner's)."""
        self.train_actor.load_state_dict(state["actor"])
        self.critic.load_state_dict(state["critic"])
        self.target_critic.load_state_dict(state["target_critic"])
        self.actor_opt.load_state_dict(state["actor_opt"])
        self.critic_opt.load_state_dict(state["critic_opt"])
        self.publish_actor()
