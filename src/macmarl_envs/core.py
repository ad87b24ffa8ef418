"""The batched environment contract: B copies of one env stepped together as arrays.

Every macmarl environment is written once, as a subclass of :class:`VecEnvCore`. The rules
operate on arrays with a leading batch axis ``B`` (the env copies); the learner steps this
core directly, and the PettingZoo :class:`~macmarl_envs.parallel.MacroParallelEnv` is a thin
view over a core with ``B = 1``. There is never a second copy of the rules.

Shapes (``N`` agents, ``D`` observation size, ``A`` actions, ``S`` state size):

* ``reset(seed)`` -> ``(obs [B, N, D] float32, ready [B, N] bool)``; every agent is ready.
* ``step(actions [B, N] int)`` -> :class:`StepResult`. Actions of busy agents (not ready) are
  ignored, whatever their value; a ready agent's action must lie in ``0..A-1``.
* ``state()`` -> ``[B, S] float32``; ``action_mask()`` -> ``[B, N, A] int8``.

Episode ends and auto-reset: an env copy *terminates* when its rules say so and is *truncated*
after ``max_cycles`` micro-steps without termination. With ``autoreset=True`` (the default)
an ended copy is reset inside the same ``step`` call: ``obs`` and ``ready`` then already
describe the first step of its next episode (all agents ready), while ``final_obs`` and
``final_ready`` keep the last observation and ready flags of the episode that ended (this
is what a learner bootstraps from on truncation). With ``autoreset=False`` an ended copy
must be reset explicitly before it is stepped again.

Seeding: ``reset(seed=s)`` gives env copy ``b`` its own generator seeded with ``s + b`` (or
with ``seed[b]`` when a sequence is given), so copy ``b`` of a batched core reproduces a
single env reset with ``seed = s + b``. Auto-resets draw from the copy's own generator; no
rule ever touches NumPy's global random state.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np


@dataclass
class StepResult:
    """What one batched micro-step returns (see the module docstring for auto-reset)."""

    obs: np.ndarray  # [B, N, D] float32, the held (macro-)observation of each agent
    reward: np.ndarray  # [B] float64 team reward of this micro-step
    ready: np.ndarray  # [B, N] bool, macro-action ended (next action will be read)
    terminated: np.ndarray  # [B] bool
    truncated: np.ndarray  # [B] bool
    cur_macro: np.ndarray  # [B, N] int64 macro-action each agent executed during the step
    final_obs: np.ndarray  # [B, N, D] float32, obs at the end of the step, before any reset
    final_ready: np.ndarray  # [B, N] bool, ready flags at the end of the step, before any reset

    @property
    def done(self) -> np.ndarray:
        return self.terminated | self.truncated


SeedLike = "int | Sequence[int] | None"


class VecEnvCore(ABC):
    """Base class of every batched env core. Subclasses implement the rules.

    A subclass sets the class/instance attributes below in ``__init__`` (before calling
    ``super().__init__``) and implements :meth:`_reset_envs`, :meth:`_step`,
    :meth:`state` and :meth:`render_frame`. It keeps its per-agent arrays in
    ``self._obs`` ``[B, N, D]``, ``self._ready`` ``[B, N]`` and ``self._cur_macro`` ``[B, N]``.
    """

    name: str = "core"
    n_agents: int
    obs_dim: int
    n_actions: int
    state_dim: int
    is_macro: bool = True
    action_names: tuple[str, ...] = ()

    def __init__(self, num_envs: int = 1, max_cycles: int = 100, autoreset: bool = True):
        if int(num_envs) < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs!r}")
        if int(max_cycles) < 1:
            raise ValueError(f"max_cycles must be >= 1, got {max_cycles!r}")
        self.num_envs = int(num_envs)
        self.max_cycles = int(max_cycles)
        self.autoreset = bool(autoreset)
        B, N = self.num_envs, self.n_agents
        self._obs = np.zeros((B, N, self.obs_dim), dtype=np.float32)
        self._ready = np.ones((B, N), dtype=bool)
        self._cur_macro = np.full((B, N), -1, dtype=np.int64)
        self._t = np.zeros(B, dtype=np.int64)
        self._ended = np.zeros(B, dtype=bool)
        self._any_ended = False
        self._all_actions = np.ones((B, N, self.n_actions), dtype=np.int8)
        self._all_actions.flags.writeable = False
        self._rngs: list[np.random.Generator] = [np.random.default_rng(b) for b in range(B)]
        self._has_reset = False

    # ------------------------------------------------------------------ public API
    def reset(
        self, seed: int | Sequence[int] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Reset every env copy; returns ``(obs, ready)`` copies."""
        if seed is not None:
            seeds = self._expand_seed(seed)
            self._rngs = [np.random.default_rng(s) for s in seeds]
        elif not self._has_reset:
            self._rngs = [np.random.default_rng() for _ in range(self.num_envs)]
        idx = np.arange(self.num_envs)
        self._reset_envs(idx, options)
        self._t[:] = 0
        self._ended[:] = False
        self._any_ended = False
        self._ready[:] = True
        self._cur_macro[:] = -1
        self._has_reset = True
        return self._obs.copy(), self._ready.copy()

    def reset_envs(self, env_ids: Sequence[int] | np.ndarray, options: dict[str, Any] | None = None) -> None:
        """Reset only the given env copies (their generators continue)."""
        idx = np.asarray(env_ids, dtype=np.int64).reshape(-1)
        if idx.size == 0:
            return
        self._reset_envs(idx, options)
        self._t[idx] = 0
        self._ended[idx] = False
        self._any_ended = bool(self._ended.any())
        self._ready[idx] = True
        self._cur_macro[idx] = -1

    def step(self, actions: np.ndarray | Sequence[Sequence[int]]) -> StepResult:
        """Advance every env copy by one micro-step."""
        if not self._has_reset:
            raise RuntimeError(f"{self.name}: call reset() before step()")
        if self._any_ended:
            raise RuntimeError(
                f"{self.name}: env copies {np.flatnonzero(self._ended).tolist()} have ended; "
                "reset them before stepping (autoreset=False)"
            )
        acts = self.check_actions(actions)
        reward, terminated = self._step(acts)
        self._t += 1
        terminated = np.asarray(terminated, dtype=bool)
        truncated = (self._t >= self.max_cycles) & ~terminated
        done = terminated | truncated
        final_obs = self._obs.copy()
        final_ready = self._ready.copy()
        cur_macro = self._cur_macro.copy()
        any_done = bool(done.any())
        if any_done:
            ended = np.flatnonzero(done)
            if self.autoreset:
                self.reset_envs(ended)
            else:
                self._ended[ended] = True
                self._any_ended = True
        return StepResult(
            obs=self._obs.copy() if any_done else final_obs,
            reward=np.asarray(reward, dtype=np.float64),
            ready=self._ready.copy() if any_done else final_ready,
            terminated=terminated,
            truncated=truncated,
            cur_macro=cur_macro,
            final_obs=final_obs,
            final_ready=final_ready,
        )

    @property
    def ready(self) -> np.ndarray:
        """``[B, N]`` bool: whose action the next ``step`` reads."""
        return self._ready.copy()

    @property
    def elapsed(self) -> np.ndarray:
        """``[B]`` micro-steps taken in each copy's current episode."""
        return self._t.copy()

    def action_mask(self) -> np.ndarray:
        """``[B, N, A]`` int8 availability of each action (all ones unless overridden; read-only)."""
        return self._all_actions

    def check_actions(self, actions: np.ndarray | Sequence[Sequence[int]]) -> np.ndarray:
        """Validate a joint action batch; busy agents may send anything (e.g. -1)."""
        acts = np.asarray(actions)
        if acts.shape != (self.num_envs, self.n_agents):
            raise ValueError(
                f"{self.name}: actions must have shape {(self.num_envs, self.n_agents)}, got {acts.shape}"
            )
        if acts.dtype.kind not in "iu":
            if not np.all(np.isfinite(acts)) or not np.all(acts == np.round(acts)):
                bad = np.argwhere(~(np.isfinite(acts) & (acts == np.round(acts))) & self._ready)
                if bad.size:
                    b, i = bad[0]
                    raise ValueError(
                        f"{self.name}: env {b} agent_{i}: action {acts[b, i]!r} is not an integer"
                    )
            acts = np.where(np.isfinite(acts), acts, -1).astype(np.int64)
        else:
            acts = acts.astype(np.int64, copy=False)
        invalid = ((acts < 0) | (acts >= self.n_actions)) & self._ready
        if invalid.any():
            b, i = np.argwhere(invalid)[0]
            raise ValueError(
                f"{self.name}: env {b} agent_{i} is ready and got action {int(acts[b, i])}, "
                f"outside 0..{self.n_actions - 1}"
            )
        return acts

    # ------------------------------------------------------------------ subclass hooks
    @abstractmethod
    def _reset_envs(self, idx: np.ndarray, options: dict[str, Any] | None) -> None:
        """Reset env copies ``idx``: rebuild their state and write ``self._obs[idx]``."""

    @abstractmethod
    def _step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Apply one micro-step to all copies; update ``_obs``, ``_ready``, ``_cur_macro``.

        Returns ``(reward [B] float64, terminated [B] bool)``.
        """

    @abstractmethod
    def state(self) -> np.ndarray:
        """``[B, S]`` float32 global state."""

    @abstractmethod
    def render_frame(self, index: int = 0, mode: str = "ansi") -> str | np.ndarray:
        """Picture of env copy ``index``: ``"ansi"`` text map or ``"rgb_array"`` uint8 image."""

    # ------------------------------------------------------------------ running state (checkpoints)
    def get_state(self) -> dict[str, Any]:
        """The copies' running state as arrays and plain values (what a checkpoint stores).

        ``arrays``: a copy of every writable NumPy array attribute and of every NamedTuple of
        arrays (a kernel's state); ``rngs``: each copy's generator as its bit-generator state;
        ``flags``: the reset/ended flags. Everything else is configuration, rebuilt by
        ``__init__`` from the same arguments. A subclass with running state in other objects
        adds it by extending this method and :meth:`set_state`.
        """
        arrays: dict[str, Any] = {}
        for name, value in vars(self).items():
            if isinstance(value, np.ndarray) and value.flags.writeable:
                arrays[name] = value.copy()
            elif isinstance(value, tuple) and hasattr(value, "_fields") and value and all(
                    isinstance(v, np.ndarray) for v in value):
                arrays[name] = {f: v.copy() for f, v in zip(value._fields, value)}
        return {"arrays": arrays, "rngs": [g.bit_generator.state for g in self._rngs],
                "flags": {"any_ended": self._any_ended, "has_reset": self._has_reset}}

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`get_state` returned, writing arrays in place (views stay shared).

        Raises ``ValueError`` naming the first array whose shape or dtype does not fit this core.
        """
        for name, saved in state["arrays"].items():
            current = getattr(self, name, None)
            pairs = ([(name, current, saved)] if not isinstance(saved, dict) else
                     [(f"{name}.{f}", getattr(current, f, None), v) for f, v in saved.items()])
            for label, target, value in pairs:
                if not isinstance(target, np.ndarray) or target.shape != value.shape or target.dtype != value.dtype:
                    have = f"{target.dtype}{list(target.shape)}" if isinstance(target, np.ndarray) else "nothing"
                    raise ValueError(f"{self.name}: saved state {label} is {value.dtype}{list(value.shape)}, this "
                                     f"core has {have}")
                if not target.flags.writeable:  # a constant of this core (a v1 file's unpickled core saved it too)
                    if not np.array_equal(target, value):
                        raise ValueError(f"{self.name}: saved state {label} differs from this core's constant")
                    continue
                target[...] = value
        rngs = []
        for saved in state["rngs"]:
            kind = getattr(np.random, str(saved["bit_generator"]), None)
            if not (isinstance(kind, type) and issubclass(kind, np.random.BitGenerator)):
                raise ValueError(f"{self.name}: saved state names no NumPy bit generator ({saved['bit_generator']!r})")
            bit_generator = kind()
            bit_generator.state = saved
            rngs.append(np.random.Generator(bit_generator))
        if len(rngs) != self.num_envs:
            raise ValueError(f"{self.name}: saved state has {len(rngs)} generators for {self.num_envs} env copies")
        self._rngs = rngs
        self._any_ended = bool(state["flags"]["any_ended"])
        self._has_reset = bool(state["flags"]["has_reset"])

    # ------------------------------------------------------------------ helpers
    def rng(self, index: int) -> np.random.Generator:
        """The generator of env copy ``index`` (for randomized layouts)."""
        return self._rngs[index]

    def _expand_seed(self, seed: int | Sequence[int]) -> list[int]:
        if isinstance(seed, (int, np.integer)):
            return [int(seed) + b for b in range(self.num_envs)]
        seeds = [int(s) for s in seed]
        if len(seeds) != self.num_envs:
            raise ValueError(f"{self.name}: got {len(seeds)} seeds for {self.num_envs} env copies")
        return seeds
