"""Learners of macmarl. One actor-critic learner; algorithms differ by configuration.

Extension points (keys are what ``algo.critic`` / ``algo.loss`` / ``algo.return_target``
name in the config):

* :data:`CRITICS`: ``name -> builder(cfg, n_agents, obs_dim, max_len) -> critic module``
  (interface of :mod:`macmarl.networks.critic`);
* :data:`RETURN_TARGETS`: ``name -> fn(batch, values, cfg, gamma) -> (advantages, targets)``;
* :data:`LOSSES`: ``name -> fn(logp, logp_old, adv, valid, cfg) -> (loss, diagnostics)``, filled
  together with the learner that uses them by ``factory.register_learner``.
"""

from macmarl.algorithms import baselines  # noqa: F401  (registers the baselines' critics, targets, losses)
from macmarl.algorithms.components import CRITICS, LOSSES, RETURN_TARGETS
from macmarl.algorithms.factory import LEARNERS, build_learner
from macmarl.algorithms.learner import ActorCriticLearner
from macmarl.algorithms.td_learner import MacroTDLearner

__all__ = ["CRITICS", "LEARNERS", "LOSSES", "RETURN_TARGETS", "ActorCriticLearner", "MacroTDLearner",
           "build_learner"]
