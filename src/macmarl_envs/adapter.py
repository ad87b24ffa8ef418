"""Use a user's own PettingZoo ``ParallelEnv`` with the macmarl runner and learners.

:class:`ParallelEnvCore` turns a list of env instances (or a factory and a count) into a
:class:`~macmarl_envs.core.VecEnvCore`. An env whose ``infos[agent]`` carry ``"macro_ready"``
is asynchronous (an agent's action is read only when it is ready; busy agents are sent
``-1``); without it every agent is ready at every step (synchronous). ``infos[agent]
["action_mask"]``, when present, masks actions. All agents must share one observation size
and one ``Discrete`` action count (the learner stacks per-agent networks).
"""

from __future__ import annotations

from typing import Any, Callable, Sequence

import numpy as np
from gymnasium import spaces

from macmarl_envs.core import VecEnvCore


class ParallelEnvCore(VecEnvCore):
    """``num_envs`` PettingZoo parallel envs stepped as one batched core (in this process)."""

    name = "pettingzoo"

    def __init__(self, envs: Sequence[Any] | Callable[[], Any], num_envs: int | None = None,
                 max_cycles: int | None = None, autoreset: bool = True):
        if callable(envs):
            if num_envs is None:
                raise ValueError("ParallelEnvCore(factory) needs num_envs")
            envs = [envs() for _ in range(int(num_envs))]
        envs = list(envs)
        if not envs:
            raise ValueError("ParallelEnvCore needs at least one env")
        if num_envs is not None and int(num_envs) != len(envs):
            raise ValueError(f"got {len(envs)} envs but num_envs={num_envs}")
        self.envs = envs
        first = envs[0]
        self.agent_names = list(first.possible_agents)
        self.n_agents = len(self.agent_names)
        self.obs_dim, self.n_actions = self._shapes(first)
        self.state_dim = 1
        self.name = str(getattr(first, "metadata", {}).get("name", "pettingzoo"))
        if max_cycles is None:
            max_cycles = getattr(first, "max_cycles", None)
        if max_cycles is None:
            raise ValueError("ParallelEnvCore needs max_cycles (the env has no max_cycles attribute)")
        super().__init__(len(envs), int(max_cycles), autoreset)
        self._mask = np.ones((self.num_envs, self.n_agents, self.n_actions), np.int8)
        self.asynchronous = False

    def _shapes(self, env: Any) -> tuple[int, int]:
        dims, acts = set(), set()
        for agent in self.agent_names:
            a_space = env.action_space(agent)
            if not isinstance(a_space, spaces.Discrete):
                raise ValueError(f"agent {agent!r} has action space {a_space}; only Discrete is supported")
            dims.add(int(spaces.flatdim(env.observation_space(agent))))
            acts.add(int(a_space.n))
        if len(dims) != 1 or len(acts) != 1:
            raise ValueError(f"all agents need one observation size and action count; got sizes {sorted(dims)} "
                             f"and action counts {sorted(acts)}")
        return dims.pop(), acts.pop()

    def _read(self, b: int, obs: dict, infos: dict, ready_default: bool) -> None:
        for i, agent in enumerate(self.agent_names):
            if agent in obs:
                self._obs[b, i] = np.asarray(obs[agent], np.float32).reshape(-1)
            info = infos.get(agent, {}) if infos else {}
            if "macro_ready" in info:
                self.asynchronous = True
                self._ready[b, i] = bool(info["macro_ready"])
            else:
                self._ready[b, i] = ready_default
            if "action_mask" in info:
                self._mask[b, i] = np.asarray(info["action_mask"], np.int8)
            if "cur_macro" in info:
                self._cur_macro[b, i] = int(info["cur_macro"])

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore the batched arrays and generators; the wrapped envs (Python objects, not in a
        checkpoint) are at their saved state again only once reset, so a copy stepped before its
        reset raises (resume continuous collection of such envs is not possible)."""
        super().set_state(state)
        self._restored = np.ones(self.num_envs, bool)

    def _reset_envs(self, idx: np.ndarray, options: dict[str, Any] | None) -> None:
        if hasattr(self, "_restored"):
            self._restored[idx] = False
        for b in idx:
            seed = int(self._rngs[b].integers(2**31 - 1))
            obs, infos = self.envs[b].reset(seed=seed, options=options)
            self._read(int(b), obs, infos, True)

    def _step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if hasattr(self, "_restored") and self._restored.any():
            raise RuntimeError(f"{self.name}: copies {self._restored.nonzero()[0].tolist()} were restored from a "
                               "checkpoint in the middle of an episode, but a PettingZoo env's own state is not "
                               "stored in checkpoints: resume such runs with train.collection=faithful (every "
                               "collection resets all copies)")
        reward = np.zeros(self.num_envs)
        terminated = np.zeros(self.num_envs, bool)
        for b, env in enumerate(self.envs):
            live = list(env.agents)
            act = {a: int(actions[b, i]) if self._ready[b, i] else -1
                   for i, a in enumerate(self.agent_names) if a in live}
            obs, rewards, terms, truncs, infos = env.step(act)
            self._cur_macro[b] = np.where(self._ready[b], actions[b], self._cur_macro[b])
            self._read(b, obs, infos, True)
            reward[b] = float(np.mean([rewards[a] for a in rewards])) if rewards else 0.0
            terminated[b] = any(terms.values())
            if any(truncs.values()) and not terminated[b]:
                # The base class truncates when the step counter reaches max_cycles.
                self._t[b] = self.max_cycles - 1
        return reward, terminated

    def action_mask(self) -> np.ndarray:
        return self._mask.copy()

    def state(self) -> np.ndarray:
        return np.zeros((self.num_envs, 1), np.float32)

    def render_frame(self, index: int = 0, mode: str = "ansi") -> str | np.ndarray:
        return self.envs[index].render()
