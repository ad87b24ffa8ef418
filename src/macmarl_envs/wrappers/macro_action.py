"""Macro-actions for any PettingZoo ParallelEnv: options in, the macmarl contract out.

A macro-action is an *option* (Sutton, Precup and Singh, 1999): an initiation test (may it
start now?), a micro-policy (which primitive action to send at each micro-step) and a
termination test (has it ended?), each a function of an :class:`OptionContext` that holds the
wrapped env (for ``state()`` or its internals), the agent's name, its latest micro-observation
and the micro-steps the option has run. ``MacroActionWrapper(env, macro_actions)`` turns a
micro-action env into a macmarl-contract env:

* the action of agent ``i`` is an index into its macro-actions (``Discrete(K)``);
* one ``step()`` is one micro-step of the wrapped env: every agent sends the primitive action
  of the option it is running; busy agents' macro actions are ignored, as in every macmarl env;
* ``infos[agent]`` carries ``macro_ready`` (its option terminated in this micro-step; True for
  everyone at reset), ``cur_macro`` (the option run during the step, -1 at reset),
  ``action_mask`` (int8: the initiation tests, evaluated when the agent becomes ready), and
  keeps the wrapped env's own info keys;
* the observation of a busy agent is the one it received when it last became ready (the held
  macro-observation), that of a ready agent is new;
* ``rewards`` are the team reward of the micro-step, the same for every agent: the mean of the
  wrapped env's rewards (``team_reward="sum"`` or any function of the rewards dict instead).
  The sum over the micro-steps of a macro-action is what the learners' macro-level returns
  build (with the discount per micro-step), and what
  :class:`~macmarl_envs.wrappers.ready_only.ReadyOnlyParallelEnv` delivers per agent;
* a ready agent whose every initiation test fails, a macro index outside ``0..K-1`` or one
  whose initiation test fails, raise ``ValueError`` naming the agent and the macro-action;
* an option that runs ``max_steps`` micro-steps without its termination test firing is
  truncated: the agent becomes ready, ``infos[agent]["macro_truncated"]`` is True and a warning
  names the agent and the macro-action (``on_limit="raise"`` raises a ``RuntimeError`` instead).

PettingZoo's tests ``parallel_api_test`` and (through ``parallel_to_aec``) ``api_test`` and
``seed_test`` apply and pass wherever the wrapped env passes them. ``parallel_seed_test``
samples actions without the mask, so it applies only where every option can always start (a
masked choice raises here).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence

import numpy as np
from gymnasium import spaces
from pettingzoo.utils import BaseParallelWrapper

from macmarl_envs.parallel import as_int
from macmarl_envs.wrappers.contract import check_parallel_env


@dataclass(frozen=True)
class OptionContext:
    """What an option's tests and micro-policy see."""

    env: Any  # the wrapped ParallelEnv (``env.state()``, ``env.unwrapped`` for internals)
    agent: str
    obs: Any  # the agent's latest micro-observation
    steps: int  # micro-steps this option has run so far (0 when it is about to start)


def _always(ctx: OptionContext) -> bool:
    return True


@dataclass(frozen=True)
class MacroAction:
    """One option: ``policy(ctx) -> primitive action``, ``done(ctx) -> bool``, ``can_start(ctx) -> bool``.

    ``done`` is tested after every micro-step the option runs (so an option lasts at least one
    micro-step); ``max_steps`` bounds its length (``None``: the wrapper's ``max_macro_steps``).
    """

    name: str
    policy: Callable[[OptionContext], Any]
    done: Callable[[OptionContext], bool] = _always  # default: one micro-step
    can_start: Callable[[OptionContext], bool] = _always
    max_steps: int | None = None


TeamReward = Callable[[Mapping[str, float]], float]


def mean_reward(rewards: Mapping[str, float]) -> float:
    return float(np.mean(list(rewards.values()))) if rewards else 0.0


def sum_reward(rewards: Mapping[str, float]) -> float:
    return float(sum(rewards.values()))


_TEAM_REWARDS: dict[str, TeamReward] = {"mean": mean_reward, "sum": sum_reward}


class MacroActionWrapper(BaseParallelWrapper):
    """A micro-action ParallelEnv driven by options (see the module docstring)."""

    def __init__(self, env: Any, macro_actions: Sequence[MacroAction] | Mapping[str, Sequence[MacroAction]],
                 team_reward: str | TeamReward = "mean", max_macro_steps: int = 1000,
                 on_limit: str = "truncate"):
        check_parallel_env(env, "MacroActionWrapper")
        super().__init__(env)
        agents = list(env.possible_agents)
        if isinstance(macro_actions, Mapping):
            missing = [a for a in agents if a not in macro_actions]
            if missing:
                raise ValueError(f"MacroActionWrapper: no macro-actions for {missing}")
            self.macro_actions = {a: tuple(macro_actions[a]) for a in agents}
        else:
            self.macro_actions = {a: tuple(macro_actions) for a in agents}
        for agent, macros in self.macro_actions.items():
            if not macros:
                raise ValueError(f"MacroActionWrapper: {agent} has no macro-actions")
            names = [m.name for m in macros]
            if len(set(names)) != len(names):
                raise ValueError(f"MacroActionWrapper: {agent} has duplicate macro-action names {names}")
        if on_limit not in ("truncate", "raise"):
            raise ValueError(f"on_limit must be 'truncate' or 'raise', got {on_limit!r}")
        if isinstance(team_reward, str):
            if team_reward not in _TEAM_REWARDS:
                raise ValueError(f"team_reward must be one of {sorted(_TEAM_REWARDS)} or a function, "
                                 f"got {team_reward!r}")
            team_reward = _TEAM_REWARDS[team_reward]
        self.team_reward = team_reward
        self.max_macro_steps = int(max_macro_steps)
        self.on_limit = on_limit
        self.possible_agents = agents
        self.action_spaces = {a: spaces.Discrete(len(m)) for a, m in self.macro_actions.items()}
        self.metadata = dict(getattr(env, "metadata", {}) or {})
        self._micro_obs: dict[str, Any] = {}
        self._held_obs: dict[str, Any] = {}
        self._ready: dict[str, bool] = {}
        self._cur: dict[str, int] = {}
        self._steps: dict[str, int] = {}
        self._mask: dict[str, np.ndarray] = {}
        self._warned: set[tuple[str, str]] = set()

    # ------------------------------------------------------------------ PettingZoo API
    @property
    def agents(self) -> list[str]:
        return self.env.agents

    @property
    def max_cycles(self) -> int:
        return getattr(self.env, "max_cycles", getattr(self.env.unwrapped, "max_cycles", None))

    @max_cycles.setter
    def max_cycles(self, value: int) -> None:
        setattr(self.env.unwrapped, "max_cycles", int(value))

    def action_space(self, agent: str) -> spaces.Space:
        return self.action_spaces[agent]

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None):
        obs, infos = self.env.reset(seed=seed, options=options)
        self._micro_obs = dict(obs)
        self._held_obs = dict(obs)
        self._ready = {a: True for a in self.env.agents}
        self._cur = {a: -1 for a in self.env.agents}
        self._steps = {a: 0 for a in self.env.agents}
        self._mask = {a: self._initiation_mask(a) for a in self.env.agents}
        return self._obs_out(list(obs)), self._infos_out(list(obs), infos, set())

    def step(self, actions: dict[str, Any]):
        if not self.env.agents:
            raise RuntimeError("MacroActionWrapper: the episode has ended; call reset() first")
        live = list(self.env.agents)
        for agent in live:
            if self._ready[agent]:
                self._start(agent, actions.get(agent))
        micro = {a: self.macro_actions[a][self._cur[a]].policy(self._ctx(a)) for a in live}
        obs, rewards, terms, truncs, infos = self.env.step(micro)
        team = self.team_reward(rewards)
        self._micro_obs.update(obs)
        truncated_macros: set[str] = set()
        for agent in obs:
            self._steps[agent] += 1
            macro = self.macro_actions[agent][self._cur[agent]]
            ready = bool(macro.done(self._ctx(agent)))
            limit = macro.max_steps if macro.max_steps is not None else self.max_macro_steps
            if not ready and self._steps[agent] >= limit:
                self._hit_limit(agent, macro, limit)
                truncated_macros.add(agent)
                ready = True
            self._ready[agent] = ready
            if ready:
                self._held_obs[agent] = obs[agent]
                if agent in self.env.agents:
                    self._mask[agent] = self._initiation_mask(agent)
        agents = list(obs)
        return (self._obs_out(agents), {a: team for a in rewards}, dict(terms), dict(truncs),
                self._infos_out(agents, infos, truncated_macros))

    # ------------------------------------------------------------------ helpers
    def _ctx(self, agent: str) -> OptionContext:
        return OptionContext(self.env, agent, self._micro_obs[agent], self._steps[agent])

    def _initiation_mask(self, agent: str) -> np.ndarray:
        ctx = self._ctx(agent)
        mask = np.array([bool(m.can_start(ctx)) for m in self.macro_actions[agent]], dtype=np.int8)
        if not mask.any():
            names = [m.name for m in self.macro_actions[agent]]
            raise ValueError(f"MacroActionWrapper: no macro-action of {agent} can start here (every "
                             f"initiation test of {names} is False); add one that always can, e.g. a one-step wait")
        return mask

    def _start(self, agent: str, value: Any) -> None:
        macros = self.macro_actions[agent]
        if value is None:
            raise ValueError(f"MacroActionWrapper: {agent} is ready (macro_ready=True) but got no action")
        k = as_int(value)
        if k is None or not 0 <= k < len(macros):
            raise ValueError(f"MacroActionWrapper: {agent} got macro-action {value!r}, outside 0..{len(macros) - 1}")
        if not self._mask[agent][k]:
            raise ValueError(f"MacroActionWrapper: {agent} chose macro-action {k} ({macros[k].name!r}), "
                             "whose initiation test is False (see infos[agent]['action_mask'])")
        self._cur[agent] = k
        self._steps[agent] = 0

    def _hit_limit(self, agent: str, macro: MacroAction, limit: int) -> None:
        message = (f"MacroActionWrapper: {agent}'s macro-action {macro.name!r} did not terminate within "
                   f"{limit} micro-steps")
        if self.on_limit == "raise":
            raise RuntimeError(message)
        if (agent, macro.name) not in self._warned:
            self._warned.add((agent, macro.name))
            warnings.warn(message + "; truncated (the agent is ready again)", RuntimeWarning, stacklevel=3)

    def _obs_out(self, agents: list[str]) -> dict[str, Any]:
        return {a: self._held_obs[a] for a in agents}

    def _infos_out(self, agents: list[str], infos: dict[str, dict], truncated: set[str]) -> dict[str, dict]:
        out = {}
        for a in agents:
            info = dict(infos.get(a, {}) or {})
            info.update(macro_ready=self._ready[a], cur_macro=int(self._cur[a]), action_mask=self._mask[a].copy())
            if a in truncated:
                info["macro_truncated"] = True
            out[a] = info
        return out
