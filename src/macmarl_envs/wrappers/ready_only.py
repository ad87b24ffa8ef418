"""A ready-only view of a macmarl-contract ParallelEnv: only agents that must decide appear.

RLlib treats an agent that is missing from the observation dict as inactive: it records no
step for it and credits the rewards it missed to its next observation.
:class:`ReadyOnlyParallelEnv` gives it that convention, so that it learns from one transition
per macro-action instead of one per micro-step. AgileRL's on-policy loop does not: it still
stores a (placeholder) row for every agent at every step, and the summed reward the view
delivers lands on the placeholder row of the step where the agent is ready again (README,
"Use with other libraries").

* ``reset`` returns every agent (all are ready).
* ``step`` returns observations, rewards and infos only for the agents whose macro-action
  ended in that micro-step (``infos[agent]["macro_ready"]``), and for every remaining agent at
  the episode end. Each agent's rewards are summed over the micro-steps since its last
  observation and delivered with the next one, so per-agent returns equal the env's.
* ``terminations`` / ``truncations`` hold every live agent at every step (a library that
  computes ``all(terminations.values())`` never sees an empty dict).
* Actions of busy agents are dropped before the wrapped env sees them; a ready agent with no
  action raises a ``ValueError`` naming it.

PettingZoo's tests: ``parallel_seed_test`` applies and passes (it samples without the action
mask, so over a ``MacroActionWrapper`` it applies only where every option can always start).
``parallel_api_test`` does not
apply: it samples an action from ``obs[agent]`` for every live agent at every step, and
expects every live agent in every returned dict, which is the padding this view removes. Nor
do ``parallel_to_aec`` and the AEC tests on top of it (the converter also reads every
agent's observation each cycle): :func:`~macmarl_envs.wrappers.ready_aec.ready_aec` is the AEC
form of this view and passes them.
"""

from __future__ import annotations

from typing import Any

from pettingzoo.utils import BaseParallelWrapper

from macmarl_envs.wrappers.contract import check_contract_infos, check_parallel_env


class ReadyOnlyParallelEnv(BaseParallelWrapper):
    """Observations, rewards and infos only for ready agents (see the module docstring)."""

    def __init__(self, env: Any):
        check_parallel_env(env, "ReadyOnlyParallelEnv")
        super().__init__(env)
        self._pending: dict[str, float] = {}
        self._ready: dict[str, bool] = {}

    @property
    def max_cycles(self) -> int:
        return self.env.max_cycles

    @max_cycles.setter
    def max_cycles(self, value: int) -> None:
        self.env.max_cycles = value

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None):
        obs, infos = self.env.reset(seed=seed, options=options)
        check_contract_infos(infos, list(self.env.agents), "ReadyOnlyParallelEnv")
        self._pending = {a: 0.0 for a in self.env.agents}
        self._ready = {a: bool(infos[a]["macro_ready"]) for a in self.env.agents}
        return obs, infos

    def step(self, actions: dict[str, Any]):
        live = list(self.env.agents)
        for agent in live:
            if self._ready[agent] and agent not in actions:
                raise ValueError(f"ReadyOnlyParallelEnv: {agent} is ready (macro_ready=True) but got no action")
        obs, rewards, terms, truncs, infos = self.env.step(
            {a: act for a, act in actions.items() if self._ready.get(a, False)})
        for agent, r in rewards.items():
            self._pending[agent] = self._pending.get(agent, 0.0) + float(r)
        still = set(self.env.agents)
        out_obs, out_rew, out_info = {}, {}, {}
        for agent in live:
            ended = agent not in still or terms.get(agent, False) or truncs.get(agent, False)
            ready = ended or bool(infos.get(agent, {}).get("macro_ready", False))
            self._ready[agent] = ready
            if ready:
                out_obs[agent] = obs[agent]
                out_rew[agent] = self._pending.pop(agent) if ended else self._pending[agent]
                out_info[agent] = infos[agent]
                if not ended:
                    self._pending[agent] = 0.0
        term_out = {a: bool(terms.get(a, False)) for a in live}
        trunc_out = {a: bool(truncs.get(a, False)) for a in live}
        return out_obs, out_rew, term_out, trunc_out, out_info
