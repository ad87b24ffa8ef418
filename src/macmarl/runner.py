"""The one runner: steps a batched env core with the actors and records episodes.

Per micro-step, and only if some agent is ready, one fused kernel
(:class:`~macmarl.networks.fused_actor.FusedActorStep`, on the actor's own weights) advances
the GRU of every ready agent of every copy and samples its action from uniforms drawn with
the runner's Generator (one ``[N, B]`` draw per such step); busy agents keep their hidden
state and send ``-1``. An actor's GRU therefore advances exactly once per own
macro-observation.

Collection modes (``collect``):

* ``faithful`` (the reference protocol, spec 1.2): every collection resets all env copies
  and actor states, runs until at least ``n`` episodes completed, keeps the last ``n``
  (FIFO) for training and counts every completed episode's length; in-flight episodes are
  thrown away.
* ``continuous``: env copies keep running across collections (no discarded steps); all
  episodes completed during the collection are returned and counted. Episodes that span
  an update were partly collected by the previous policy (PPO's ratio then starts from the
  current policy, as the reference computes "old" log-probabilities after collection).

A training runner may carry a :class:`~macmarl.exploration.StateNoveltyBonus` (``algo.novelty_coef``,
beyond the paper): it adds to the rewards the buffer records, never to the returns the runner reports.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from macmarl.buffer import Episode, RolloutBuffer
from macmarl.exploration import StateNoveltyBonus
from macmarl.networks.actor import StackedActor
from macmarl.networks.fused_actor import FusedActorStep
from macmarl_envs.core import VecEnvCore

COLLECTION_MODES = ("faithful", "continuous")
_NO_FLOATS, _NO_INTS = np.zeros(0), np.zeros(0, np.int64)


def has_action_masks(core: VecEnvCore) -> bool:
    """Whether ``core`` overrides the all-ones ``action_mask`` of the base class."""
    return type(core).action_mask is not VecEnvCore.action_mask


@dataclass
class Collected:
    episodes: list[Episode]  # the training episodes (faithful: the last n completed)
    counted_steps: int  # micro-steps of every completed episode (the paper's Timesteps)
    completed: int  # number of completed episodes
    executed_steps: int  # micro-steps executed in all copies, including discarded ones


@dataclass
class EvalResult:
    returns: np.ndarray  # undiscounted returns of every completed evaluation episode
    disc_returns: np.ndarray
    lengths: np.ndarray


class Runner:
    """Drives ``core`` with ``actor``; draws action samples from ``rng`` (a NumPy Generator)."""

    def __init__(self, core: VecEnvCore, actor: StackedActor, rng: np.random.Generator, gamma: float,
                 mode: str = "faithful", record: bool = True, novelty: StateNoveltyBonus | None = None):
        if mode not in COLLECTION_MODES:
            raise ValueError(f"collection mode must be one of {COLLECTION_MODES}, got {mode!r}")
        if not core.autoreset:
            raise ValueError("the runner needs a core with autoreset=True")
        if novelty is not None and not record:
            raise ValueError("a novelty bonus shapes training rewards; an evaluation runner (record=False) takes none")
        self.core, self.rng, self.gamma, self.mode = core, rng, gamma, mode
        self.novelty = novelty
        self.actor = actor
        B, N = core.num_envs, core.n_agents
        self.masked = has_action_masks(core)
        self.buffer = RolloutBuffer(B, N, core.obs_dim, core.max_cycles, core.n_actions if self.masked else None) \
            if record else None
        self._started = False
        self._obs = np.zeros((B, N, core.obs_dim), np.float32)
        self._ready = np.ones((B, N), bool)
        self._mask: np.ndarray | None = None
        self._t = np.zeros(B, np.int64)
        self._set_h(actor.initial_state(B))
        self._ret = np.zeros(B)
        self._disc_ret = np.zeros(B)

    @property
    def actor(self) -> StackedActor:
        return self._fused.actor

    @actor.setter
    def actor(self, actor: StackedActor) -> None:
        self._fused = FusedActorStep(actor)

    def _set_h(self, h: torch.Tensor) -> None:
        """Hidden states ``[N, B, H]``: a tensor (the checkpoint format) and the kernel's view of it."""
        self._h = h.detach().to(torch.float32).contiguous()
        self._h_np = self._h.numpy()

    # ------------------------------------------------------------------ stepping
    def _reset_all(self) -> None:
        self._obs, self._ready = self.core.reset()
        self._mask = self.core.action_mask() if self.masked else None
        self._t[:] = 0
        self._h_np[:] = 0.0
        self._ret[:] = 0.0
        self._disc_ret[:] = 0.0
        if self.buffer is not None:
            self.buffer.start(self._obs, self._ready, action_mask=self._mask)
        self._started = True

    def _act(self, eps: float) -> np.ndarray:
        """Joint actions ``[B, N]`` for the current step (-1 for busy agents)."""
        ready = self._ready
        if not ready.any():
            return np.full(ready.shape, -1, np.int64)
        u = self.rng.random((self.core.n_agents, self.core.num_envs))
        return self._fused.step(self._obs, self._t + 1, ready, self._mask, self._h_np, u, eps)

    def _step(self, eps: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """One micro-step of every copy: ``(ended ids, their returns, discounted returns, lengths)``."""
        actions = self._act(eps)
        res = self.core.step(actions)
        mask = self.core.action_mask() if self.masked else None
        self._disc_ret += (self.gamma ** self._t) * res.reward
        self._ret += res.reward
        self._t += 1
        if self.buffer is not None:
            reward = res.reward if self.novelty is None else res.reward + self.novelty(self.core.state(), res.done)
            ended = self.buffer.add(actions, reward, res.final_obs, res.final_ready, res.terminated,
                                    res.truncated, res.obs, res.ready, mask)
        else:
            ended = (res.terminated | res.truncated).nonzero()[0]
        self._obs, self._ready, self._mask = res.obs, res.ready, mask
        if not ended.size:
            return ended, _NO_FLOATS, _NO_FLOATS, _NO_INTS
        stats = (self._ret[ended], self._disc_ret[ended], self._t[ended])
        self._h_np[:, ended] = 0.0
        self._t[ended] = 0
        self._ret[ended] = 0.0
        self._disc_ret[ended] = 0.0
        return (ended, *stats)

    # ------------------------------------------------------------------ protocols
    def collect(self, n_episodes: int, eps: float) -> Collected:
        """Run until at least ``n_episodes`` training episodes completed (see the module docstring)."""
        if self.buffer is None:
            raise RuntimeError("this runner was built with record=False; it can only evaluate")
        if n_episodes < 1:
            raise ValueError(f"n_episodes must be >= 1, got {n_episodes}")
        if self.mode == "faithful" or not self._started:
            self._reset_all()
        self._fused.refresh()  # the learner may have replaced a parameter's storage since the last call
        executed = 0
        while len(self.buffer.completed) < n_episodes:
            self._step(eps)
            executed += self.core.num_envs
        done = self.buffer.pop_completed()
        counted = int(sum(ep.length for ep in done))
        kept = done[-n_episodes:] if self.mode == "faithful" else done
        return Collected(kept, counted, len(done), executed)

    def evaluate(self, n_episodes: int) -> EvalResult:
        """The paper's protocol: reset all copies, eps = 0 with sampled actions, stop once at least
        ``n_episodes`` completed (every copy finishing on that step is included)."""
        if n_episodes < 1:
            raise ValueError(f"n_episodes must be >= 1, got {n_episodes}")
        self._reset_all()
        self._fused.refresh()
        rets, discs, lens = [], [], []
        while len(rets) < n_episodes:
            _, ret, disc, length = self._step(0.0)
            rets.extend(ret.tolist())
            discs.extend(disc.tolist())
            lens.extend(length.tolist())
        if self.buffer is not None:
            self.buffer.pop_completed()
        return EvalResult(np.asarray(rets), np.asarray(discs), np.asarray(lens))

    # ------------------------------------------------------------------ checkpointing
    def state_dict(self) -> dict:
        """Arrays and plain values only (the env core as its ``get_state()``). The rollout buffer is
        stored only under continuous collection: faithful collection starts every copy afresh."""
        keep_buffer = self.buffer is not None and self.mode == "continuous"
        return {
            "started": self._started, "obs": self._obs.copy(), "ready": self._ready.copy(),
            "mask": None if self._mask is None else self._mask.copy(), "t": self._t.copy(),
            "h": self._h.clone(), "ret": self._ret.copy(), "disc_ret": self._disc_ret.copy(),
            "rng": self.rng.bit_generator.state, "core": self.core.get_state(),
            "buffer": self.buffer.state_dict() if keep_buffer else None,
            "novelty": None if self.novelty is None else self.novelty.state_dict(),
        }

    def load_state_dict(self, state: dict) -> None:
        if (state.get("novelty") is None) != (self.novelty is None):  # refused before anything is loaded
            raise ValueError("checkpoint and run disagree on the novelty bonus (algo.novelty_coef): resume with the "
                             "run's own configuration")
        self._started, self._obs, self._ready = state["started"], state["obs"], state["ready"]
        self._mask, self._t = state["mask"], state["t"]
        self._set_h(state["h"].clone())
        self._ret, self._disc_ret = state["ret"], state["disc_ret"]
        self.rng.bit_generator.state = state["rng"]
        self.core.set_state(state["core"])
        if self.buffer is not None and state["buffer"] is not None:
            self.buffer.load_state_dict(state["buffer"])
        if self.novelty is not None:
            self.novelty.load_state_dict(state["novelty"])
