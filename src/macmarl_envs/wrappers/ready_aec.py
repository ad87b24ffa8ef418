"""An AEC env whose ``agent_iter()`` yields only agents that must decide.

``ready_aec(env)`` turns a macmarl-contract ParallelEnv into the natural asynchronous loop::

    env = ready_aec(macmarl_envs.make("ovcA7"))
    env.reset(seed=0)
    for agent in env.agent_iter():
        obs, reward, terminated, truncated, info = env.last()
        env.step(None if terminated or truncated else policy(obs, info["action_mask"]))

Within one micro-step the ready agents take their turns in agent order; when the last of
them has acted, the wrapped env advances, micro-step after micro-step, until some agent is
ready again or the episode ends (then every remaining agent gets one last turn to step
``None``, as in any AEC env). Busy agents never get a turn and are never asked for an action.
``last()`` gives the reward accumulated since the agent's previous turn (the rewards of
every micro-step it spent busy), so per-agent returns equal the wrapped env's. It is built
on :class:`~macmarl_envs.wrappers.ready_only.ReadyOnlyParallelEnv`, which does the
filtering and the reward sums.

PettingZoo's tests: ``api_test``, ``seed_test``, ``render_test`` and ``state_test`` apply
and pass. ``max_cycles_test`` applies only where every macro-action lasts one micro-step (the
``*_micro`` envs): it expects each agent to get one turn per cycle, which is exactly what a
busy agent does not get here.
"""

from __future__ import annotations

from typing import Any

from gymnasium import spaces
from pettingzoo import AECEnv

from macmarl_envs.wrappers.ready_only import ReadyOnlyParallelEnv


class ReadyAECEnv(AECEnv):
    """AEC view of a contract ParallelEnv with turns for ready agents only."""

    def __init__(self, env: Any):
        self.par = env if isinstance(env, ReadyOnlyParallelEnv) else ReadyOnlyParallelEnv(env)
        self.possible_agents = list(self.par.possible_agents)
        self.metadata = dict(getattr(self.par, "metadata", {}) or {})
        self.render_mode = getattr(self.par, "render_mode", None)
        self.agents: list[str] = []
        self._obs: dict[str, Any] = {}
        self._turns: list[str] = []
        self._actions: dict[str, Any] = {}

    @property
    def state_space(self) -> spaces.Space:
        return self.par.state_space

    def observation_space(self, agent: str) -> spaces.Space:
        return self.par.observation_space(agent)

    def action_space(self, agent: str) -> spaces.Space:
        return self.par.action_space(agent)

    def observe(self, agent: str) -> Any:
        return self._obs[agent]

    def state(self) -> Any:
        return self.par.state()

    def render(self) -> Any:
        return self.par.render()

    def close(self) -> None:
        self.par.close()

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None) -> None:
        obs, infos = self.par.reset(seed=seed, options=options)
        self.agents = list(self.par.agents)
        self._obs = dict(obs)
        self.rewards = {a: 0.0 for a in self.agents}
        self._cumulative_rewards = {a: 0.0 for a in self.agents}
        self.terminations = {a: False for a in self.agents}
        self.truncations = {a: False for a in self.agents}
        self.infos = {a: infos[a] for a in self.agents}
        self._actions = {}
        self._turns = [a for a in self.agents if a in obs]
        self.agent_selection = self._turns[0]

    def step(self, action: Any) -> None:
        agent = self.agent_selection
        if self.terminations[agent] or self.truncations[agent]:
            self._was_dead_step(action)
            return
        self._cumulative_rewards[agent] = 0.0
        self._actions[agent] = action
        self._turns.pop(0)
        self._clear_rewards()
        if not self._turns:
            self._advance()
        self._accumulate_rewards()
        self.agent_selection = self._turns[0] if self._turns else agent

    def _advance(self) -> None:
        """Step the parallel view until some agent is ready or the episode has ended."""
        actions, self._actions = self._actions, {}
        while True:
            obs, rewards, terms, truncs, infos = self.par.step(actions)
            actions = {}
            for a, r in rewards.items():
                self.rewards[a] += r
            self._obs.update(obs)
            self.infos.update(infos)
            self.terminations.update(terms)
            self.truncations.update(truncs)
            if obs:
                self._turns = [a for a in self.agents if a in obs]
                return


def ready_aec(env: Any) -> ReadyAECEnv:
    """The AEC env over ``env`` (a macmarl-contract ParallelEnv) that gives turns to ready agents only."""
    return ReadyAECEnv(env)
