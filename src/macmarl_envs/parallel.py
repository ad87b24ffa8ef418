"""PettingZoo ``ParallelEnv`` view over a batched core with one env copy.

The view adds only the dictionary interface: agent names, spaces, per-agent infos, action
validation with agent names in the messages, rendering and the PettingZoo lifecycle (agents
leave ``self.agents`` when the episode ends). All rules live in the core.

``infos[agent]`` always holds ``macro_ready`` (bool), ``cur_macro`` (int) and
``action_mask`` (int8 array), from reset on.
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from macmarl_envs.core import VecEnvCore

RENDER_MODES = ["human", "ansi", "rgb_array"]


class MacroParallelEnv(ParallelEnv):
    """A PettingZoo parallel env backed by ``core`` (``num_envs == 1``, no auto-reset).

    Subclasses (one per env family) build the core from their constructor arguments, which
    keeps them picklable and constructible from PettingZoo's registry.
    """

    metadata: dict[str, Any] = {"render_modes": RENDER_MODES, "name": "macmarl", "is_parallelizable": True}

    def __init__(self, core: VecEnvCore, render_mode: str | None = None):
        if core.num_envs != 1 or core.autoreset:
            raise ValueError("MacroParallelEnv needs a core with num_envs=1 and autoreset=False")
        if render_mode is not None and render_mode not in RENDER_MODES:
            raise ValueError(f"unknown render_mode {render_mode!r}; choose one of {RENDER_MODES}")
        self.core = core
        self.render_mode = render_mode
        self.metadata = dict(self.metadata, name=core.name)
        self.possible_agents = [f"agent_{i}" for i in range(core.n_agents)]
        self.agents: list[str] = []
        obs_space = spaces.Box(low=-np.inf, high=np.inf, shape=(core.obs_dim,), dtype=np.float32)
        obs_low, obs_high = self.observation_bounds()
        if obs_low is not None:
            obs_space = spaces.Box(low=obs_low, high=obs_high, shape=(core.obs_dim,), dtype=np.float32)
        self.observation_spaces = {a: obs_space for a in self.possible_agents}
        self.action_spaces = {a: spaces.Discrete(core.n_actions) for a in self.possible_agents}
        self.state_space = spaces.Box(low=-np.inf, high=np.inf, shape=(core.state_dim,), dtype=np.float32)
        s_low, s_high = self.state_bounds()
        if s_low is not None:
            self.state_space = spaces.Box(low=s_low, high=s_high, shape=(core.state_dim,), dtype=np.float32)
        self._obs = np.zeros((core.n_agents, core.obs_dim), dtype=np.float32)
        self._agent_names = frozenset(self.possible_agents)

    # Subclasses may narrow the spaces.
    def observation_bounds(self) -> tuple[float | None, float | None]:
        return None, None

    def state_bounds(self) -> tuple[float | None, float | None]:
        return None, None

    @property
    def max_cycles(self) -> int:
        """Micro-steps after which an episode is truncated (settable, as PettingZoo's tests do)."""
        return self.core.max_cycles

    @max_cycles.setter
    def max_cycles(self, value: int) -> None:
        if int(value) < 1:
            raise ValueError(f"max_cycles must be >= 1, got {value!r}")
        self.core.max_cycles = int(value)

    def observation_space(self, agent: str) -> spaces.Space:
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Space:
        return self.action_spaces[agent]

    # ------------------------------------------------------------------ lifecycle
    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None):
        obs, ready = self.core.reset(seed=seed, options=options)
        self.agents = list(self.possible_agents)
        self._obs = obs[0]
        cur = np.full(self.core.n_agents, -1, dtype=np.int64)
        if self.render_mode == "human":
            self.render()
        return self._obs_dict(self._obs), self._infos(ready[0], cur)

    def step(self, actions: dict[str, Any]):
        if not self.agents:
            raise RuntimeError(f"{self.core.name}: the episode has ended; call reset() first")
        joint = self._joint_action(actions)
        res = self.core.step(joint[None, :])
        self._obs = res.obs[0]
        term, trunc = bool(res.terminated[0]), bool(res.truncated[0])
        reward = float(res.reward[0])
        agents = self.agents
        obs = self._obs_dict(self._obs)
        rewards = {a: reward for a in agents}
        terminations = {a: term for a in agents}
        truncations = {a: trunc for a in agents}
        infos = self._infos(res.ready[0], res.cur_macro[0])
        if term or trunc:
            self.agents = []
        if self.render_mode == "human":
            self.render()
        return obs, rewards, terminations, truncations, infos

    def state(self) -> np.ndarray:
        return self.core.state()[0]

    def render(self, mode: str | None = None) -> str | np.ndarray | None:
        """Render in ``self.render_mode``; ``mode`` is accepted and ignored (RLlib passes one)."""
        if self.render_mode is None:
            return None
        if self.render_mode == "human":
            print(self.core.render_frame(0, "ansi"))
            return None
        return self.core.render_frame(0, self.render_mode)

    def close(self) -> None:
        pass

    # ------------------------------------------------------------------ helpers
    def _joint_action(self, actions: dict[str, Any]) -> np.ndarray:
        ready = self.core._ready[0]
        if len(actions) > len(self.possible_agents) or not self._agent_names.issuperset(actions):
            unknown = sorted(set(actions) - self._agent_names)
            raise ValueError(f"{self.core.name}: unknown agent(s) {unknown}; agents are {self.possible_agents}")
        n_actions = self.core.n_actions
        joint = np.full(self.core.n_agents, -1, dtype=np.int64)
        for i, agent in enumerate(self.possible_agents):
            value = actions.get(agent)
            if not ready[i]:
                continue  # busy: whatever was sent is ignored
            if value is None:
                raise ValueError(f"{self.core.name}: {agent} is ready (macro_ready=True) but got no action")
            index = as_int(value)
            if index is None:
                raise ValueError(f"{self.core.name}: {agent} got action {value!r}, not an integer")
            if not 0 <= index < n_actions:
                raise ValueError(f"{self.core.name}: {agent} got action {index}, outside 0..{n_actions - 1}")
            joint[i] = index
        return joint

    def _obs_dict(self, obs: np.ndarray) -> dict[str, np.ndarray]:
        return {a: obs[i].copy() for i, a in enumerate(self.possible_agents)}

    def _infos(self, ready: np.ndarray, cur_macro: np.ndarray) -> dict[str, dict[str, Any]]:
        mask = self.core.action_mask()[0]
        return {
            a: {"macro_ready": bool(ready[i]), "cur_macro": int(cur_macro[i]), "action_mask": mask[i].copy()}
            for i, a in enumerate(self.possible_agents)
        }


def as_int(value: Any) -> int | None:
    """``value`` as an int if it is an integral scalar (Python or NumPy), else None."""
    if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
        return int(value)
    try:
        arr = np.asarray(value)
        if arr.size != 1 or arr.dtype.kind not in "iuf":
            return None
        x = arr.reshape(()).item()
    except (TypeError, ValueError):
        return None
    return int(x) if float(x).is_integer() else None


def parallel_env_factory(cls: type[MacroParallelEnv], **fixed: Any) -> Callable[..., MacroParallelEnv]:
    """A ``parallel_env(**kwargs)`` constructor with some arguments fixed (used by the registry)."""

    def make(**kwargs: Any) -> MacroParallelEnv:
        return cls(**{**fixed, **kwargs})

    return make
