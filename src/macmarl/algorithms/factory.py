"""Which learner class an algorithm config trains with, chosen by ``algo.loss``.

``ppo`` / ``ppo_adv_norm`` (ACAC and its ablations, MAPPO) use the PPO learner; ``vanilla``
(ACAC-Vanilla, Mac-NIACC, Mac-IAICC) uses the baselines' one-epoch TD learner.
"""

from __future__ import annotations

from typing import Any

from macmarl.algorithms.components import lookup
from macmarl.algorithms.learner import ActorCriticLearner
from macmarl.algorithms.td_learner import MacroTDLearner

LEARNERS: dict[str, type[ActorCriticLearner]] = {
    "ppo": ActorCriticLearner, "ppo_adv_norm": ActorCriticLearner, "vanilla": MacroTDLearner,
}


def build_learner(cfg: Any, n_agents: int, obs_dim: int, n_actions: int, max_len: int,
                  gamma: float) -> ActorCriticLearner:
    """The learner of ``cfg`` (an ``algo`` config) for one env shape."""
    return lookup(LEARNERS, cfg.loss, "algo.loss")(cfg, n_agents, obs_dim, n_actions, max_len, gamma)
