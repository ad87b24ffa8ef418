"""The learner registry: which learner class trains an ``algo.loss``, and what that learner reads.

A learner is registered once, by :func:`register_learner`, with its actor losses (the
``algo.loss`` names it trains) and the learner-specific ``algo`` options it reads. The PPO
learner (``ppo``, ``ppo_adv_norm``: ACAC and its ablations, MAPPO) reads ``n_epochs``,
``clip_ratio`` and ``ent_coef``; the baselines' one-epoch TD learner (``vanilla``:
ACAC-Vanilla, Mac-NIACC, Mac-IAICC) reads ``advantage_at`` and ``faithful_bootstrap_time``.
:func:`build_learner` first runs :func:`check_algo`, which refuses an option that some learner
reads set away from its schema default on a learner that does not read it: such a setting
would change nothing, and an ablation would report the baseline under another name.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, fields
from typing import Any

from macmarl.algorithms.baselines import ppo_adv_norm_loss, vanilla_loss
from macmarl.algorithms.components import LOSSES, lookup, ppo_loss
from macmarl.algorithms.learner import ActorCriticLearner
from macmarl.algorithms.td_learner import MacroTDLearner
from macmarl.config import AlgoConfig, ConfigError


@dataclass(frozen=True)
class LearnerKind:
    """A registered learner: its class and the learner-specific ``algo`` options it reads."""

    learner: type[ActorCriticLearner]
    reads: frozenset[str]


LEARNERS: dict[str, LearnerKind] = {}  # algo.loss -> the learner that trains it


def register_learner(learner: type[ActorCriticLearner], losses: Mapping[str, Callable[..., Any]],
                     reads: Iterable[str] = ()) -> None:
    """Register ``learner`` as the trainer of each ``algo.loss`` in ``losses`` (name -> actor loss).

    ``reads``: the ``algo`` options only some learners read; the others must leave them at
    their schema defaults.
    """
    kind = LearnerKind(learner, frozenset(reads))
    unknown = kind.reads - {f.name for f in fields(AlgoConfig)}
    if unknown:
        raise ValueError(f"{learner.__name__} declares options the schema lacks: {sorted(unknown)}")
    for name, loss in losses.items():
        LOSSES[name] = loss
        LEARNERS[name] = kind


register_learner(ActorCriticLearner, {"ppo": ppo_loss, "ppo_adv_norm": ppo_adv_norm_loss},
                 reads=("n_epochs", "clip_ratio", "ent_coef", "entropy_of"))
register_learner(MacroTDLearner, {"vanilla": vanilla_loss}, reads=("advantage_at", "faithful_bootstrap_time"))


def check_algo(cfg: Any) -> None:
    """Refuse an ``algo`` config with a setting its learner would ignore, naming the key and the learner.

    Also the time-embedding rule (spec 3.1): the critic embeds time whenever the actors do, as
    the reference launcher forces, so ``time_emb=false`` with ``time_emb_actor=true`` is refused.
    """
    kind = lookup(LEARNERS, cfg.loss, "algo.loss")
    defaults = AlgoConfig()
    ignored = set().union(*(k.reads for k in LEARNERS.values())) - kind.reads
    for key in sorted(ignored):
        value, default = getattr(cfg, key), getattr(defaults, key)
        if value != default:
            raise ConfigError(f"algo.{key}={value!r} would change nothing: algo.loss={cfg.loss!r} trains with "
                              f"{kind.learner.__name__}, which does not read algo.{key}; leave it at {default!r}")
    if cfg.time_emb_actor and not cfg.time_emb:
        raise ConfigError("algo.time_emb=false would change nothing while algo.time_emb_actor=true: the critic "
                          "embeds time whenever the actors do (spec 3.1); set both false (algo=acac_no_te)")


def build_learner(cfg: Any, n_agents: int, obs_dim: int, n_actions: int, max_len: int,
                  gamma: float, precision: str = "fp32", device: str = "cpu") -> ActorCriticLearner:
    """The learner of ``cfg`` (an ``algo`` config) for one env shape, after :func:`check_algo`;
    ``precision`` and ``device`` are ``train.precision`` / ``train.device``
    (:mod:`macmarl.algorithms.precision`)."""
    check_algo(cfg)
    return LEARNERS[cfg.loss].learner(cfg, n_agents, obs_dim, n_actions, max_len, gamma, precision, device)
