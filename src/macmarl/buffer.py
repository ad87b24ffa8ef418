"""The one rollout buffer of macmarl: per-micro-step recording and the decision-point views.

:class:`RolloutBuffer` records ``B`` env copies stepped together (observations, per-agent
ready flags, sent actions, team rewards, action masks) into per-copy slots and closes an
:class:`Episode` whenever a copy's episode ends. :func:`build_batch` turns a list of
episodes into the padded tensors every learner reads (:class:`Batch`):

* the *decision points* ``l_0 = 0 < l_1 < ... < l_K`` of each episode (steps where any agent
  is ready; the step after the last micro-step counts when some agent finished there), with
  every agent's held observation, its start flag and the 1-based time ``l + 1`` at each point.
  This is also the *padded view* (each agent's held observation at every joint decision
  point) that padding-based critics read;
* the ``K`` complete joint segments: discounted team reward ``R_k`` and length ``tau_k``;
  a trailing partial segment (episode ended while every agent was busy) is dropped;
* each agent's completed macro-actions (its own squeezed sequence): observation, action,
  start time, joint segment index of the start, own discounted reward and duration;
  an agent's unfinished last macro-action is dropped.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from numba import njit

from macmarl import batch_kernels


@dataclass
class Episode:
    """One finished episode of ``T`` micro-steps (index ``T`` holds the state after the last step)."""

    obs: np.ndarray  # [T+1, N, D] held observation before each step (T: after the last step)
    ready: np.ndarray  # [T+1, N] bool start flags s_t (T: macro-actions that ended at the last step)
    actions: np.ndarray  # [T, N] int64 action sent (-1 for busy agents)
    reward: np.ndarray  # [T] float64 team reward
    terminated: bool
    truncated: bool
    action_mask: np.ndarray | None = None  # [T+1, N, A] int8, None when every action is always available

    @property
    def length(self) -> int:
        return int(self.reward.shape[0])


@njit(cache=True)
def _record_step(t, actions, reward, obs, ready, mask, buf_actions, buf_reward, buf_obs, buf_ready, buf_mask) -> bool:
    """Write one micro-step of every copy at its own step ``t[b]`` and advance ``t``; False (nothing
    written) when a copy is already at ``max_len``. ``buf_mask`` with 0 columns: no masks."""
    B, N = actions.shape
    max_len = buf_reward.shape[1]
    for b in range(B):
        if t[b] >= max_len:
            return False
    has_mask = buf_mask.shape[3] > 0
    for b in range(B):
        s = t[b]
        buf_reward[b, s] = reward[b]
        for i in range(N):
            buf_actions[b, s, i] = actions[b, i]
            buf_ready[b, s + 1, i] = ready[b, i]
            for k in range(obs.shape[2]):
                buf_obs[b, s + 1, i, k] = obs[b, i, k]
            if has_mask:
                for k in range(buf_mask.shape[3]):
                    buf_mask[b, s + 1, i, k] = mask[b, i, k]
        t[b] = s + 1
    return True


class RolloutBuffer:
    """Records ``num_envs`` env copies step by step and collects their finished episodes."""

    def __init__(self, num_envs: int, n_agents: int, obs_dim: int, max_len: int, n_actions: int | None = None):
        if num_envs < 1 or n_agents < 1 or obs_dim < 1 or max_len < 1:
            raise ValueError(
                f"RolloutBuffer needs positive sizes, got num_envs={num_envs}, n_agents={n_agents}, "
                f"obs_dim={obs_dim}, max_len={max_len}"
            )
        B, N, L = num_envs, n_agents, max_len
        self.num_envs, self.n_agents, self.obs_dim, self.max_len = B, N, obs_dim, L
        self._obs = np.zeros((B, L + 1, N, obs_dim), dtype=np.float32)
        self._ready = np.zeros((B, L + 1, N), dtype=bool)
        self._actions = np.full((B, L, N), -1, dtype=np.int64)
        self._reward = np.zeros((B, L), dtype=np.float64)
        self._mask = None if n_actions is None else np.ones((B, L + 1, N, n_actions), dtype=np.int8)
        self._no_mask = np.ones((1, 1, 1, 0), dtype=np.int8)
        self._t = np.zeros(B, dtype=np.int64)
        self._rows = np.arange(B)
        self.completed: list[Episode] = []

    # ------------------------------------------------------------------ recording
    def start(self, obs: np.ndarray, ready: np.ndarray, env_ids: np.ndarray | None = None,
              action_mask: np.ndarray | None = None) -> None:
        """Begin new episodes in ``env_ids`` (all copies by default), discarding what they held."""
        idx = self._rows if env_ids is None else np.asarray(env_ids, dtype=np.int64)
        self._t[idx] = 0
        self._obs[idx, 0] = obs[idx]
        self._ready[idx, 0] = ready[idx]
        if self._mask is not None and action_mask is not None:
            self._mask[idx, 0] = action_mask[idx]

    def add(self, actions: np.ndarray, reward: np.ndarray, final_obs: np.ndarray, final_ready: np.ndarray,
            terminated: np.ndarray, truncated: np.ndarray, next_obs: np.ndarray, next_ready: np.ndarray,
            action_mask: np.ndarray | None = None) -> np.ndarray:
        """Record one micro-step of every copy; returns the ids of copies whose episode ended.

        ``final_*`` describe the state after the step (before any auto-reset), ``next_*`` the
        state the next step starts from (the new episode's first one for ended copies).
        """
        B, N, D = self.num_envs, self.n_agents, self.obs_dim
        actions, reward = np.asarray(actions, np.int64), np.asarray(reward, np.float64)
        final_obs, final_ready = np.asarray(final_obs, np.float32), np.asarray(final_ready, bool)
        if actions.shape != (B, N) or reward.shape != (B,) or final_obs.shape != (B, N, D) or \
                final_ready.shape != (B, N):
            raise ValueError(f"buffer.add expects actions/ready [{B}, {N}], reward [{B}], obs [{B}, {N}, {D}]; got "
                             f"{actions.shape}, {final_ready.shape}, {reward.shape}, {final_obs.shape}")
        masked = self._mask is not None and action_mask is not None
        mask = np.asarray(action_mask, np.int8) if masked else self._no_mask[0]
        if masked and mask.shape != self._mask.shape[:1] + self._mask.shape[2:]:
            raise ValueError(f"buffer.add expects an action mask {(B, N, self._mask.shape[-1])}, got {mask.shape}")
        if not _record_step(self._t, actions, reward, final_obs, final_ready, mask, self._actions, self._reward,
                            self._obs, self._ready, self._mask if masked else self._no_mask):
            raise RuntimeError(f"an episode ran past max_len={self.max_len} micro-steps without ending")
        t1 = self._t
        done = (np.asarray(terminated) | np.asarray(truncated)).nonzero()[0]
        for b in done:
            T = int(t1[b])
            self.completed.append(Episode(
                obs=self._obs[b, : T + 1].copy(),
                ready=self._ready[b, : T + 1].copy(),
                actions=self._actions[b, :T].copy(),
                reward=self._reward[b, :T].copy(),
                terminated=bool(terminated[b]),
                truncated=bool(truncated[b]),
                action_mask=None if self._mask is None else self._mask[b, : T + 1].copy(),
            ))
        if done.size:
            self.start(next_obs, next_ready, done, action_mask)
        return done

    def pop_completed(self) -> list[Episode]:
        out, self.completed = self.completed, []
        return out

    def state_dict(self) -> dict:
        return {k: v.copy() for k, v in (("obs", self._obs), ("ready", self._ready), ("actions", self._actions),
                                         ("reward", self._reward), ("t", self._t))} | {
            "mask": None if self._mask is None else self._mask.copy(), "completed": list(self.completed)}

    def load_state_dict(self, state: dict) -> None:
        self._obs, self._ready, self._actions = state["obs"].copy(), state["ready"].copy(), state["actions"].copy()
        self._reward, self._t = state["reward"].copy(), state["t"].copy()
        self._mask = None if state["mask"] is None else state["mask"].copy()
        self.completed = list(state["completed"])


# ---------------------------------------------------------------------- decision-point views
@dataclass
class Batch:
    """Padded tensors of ``E`` episodes. ``P = K_max + 1`` points, ``M`` = longest own sequence."""

    # decision points l_0..l_K (and padded view): [E, P, ...]
    point_obs: torch.Tensor  # [E, P, N, D] every agent's held observation at l_k
    point_start: torch.Tensor  # [E, P, N] bool, agent has a new macro-observation at l_k
    point_time: torch.Tensor  # [E, P] int64, l_k + 1 (0 on padding)
    point_valid: torch.Tensor  # [E, P] bool, k <= K_e
    # complete joint segments: [E, K]
    seg_reward: torch.Tensor  # [E, K] float64 R_k
    seg_len: torch.Tensor  # [E, K] int64 tau_k
    seg_valid: torch.Tensor  # [E, K] bool
    seg_start_step: torch.Tensor  # [E, K] int64 l_k
    terminated: torch.Tensor  # [E] bool: terminated at its last joint done step (else bootstrap)
    # per-agent completed macro-actions: [N, E, M]
    agent_obs: torch.Tensor  # [N, E, M, D]
    agent_action: torch.Tensor  # [N, E, M] int64 (0 on padding)
    agent_time: torch.Tensor  # [N, E, M] int64 start step + 1 (0 on padding)
    agent_seg: torch.Tensor  # [N, E, M] int64 joint segment index k of the start
    agent_end_seg: torch.Tensor  # [N, E, M] int64 joint segment in which the macro-action ends
    agent_end_step: torch.Tensor  # [N, E, M] int64 micro-step at which it ended
    agent_reward: torch.Tensor  # [N, E, M] float64 own discounted reward over the macro-action
    agent_len: torch.Tensor  # [N, E, M] int64 its duration in micro-steps
    agent_valid: torch.Tensor  # [N, E, M] bool
    agent_mask: torch.Tensor | None  # [N, E, M, A] bool available actions at the start, or None

    @property
    def num_episodes(self) -> int:
        return int(self.seg_reward.shape[0])


def build_batch(episodes: list[Episode], gamma: float, device: str | torch.device = "cpu") -> Batch:
    """Squeeze finished episodes into the padded decision-point tensors (see the module docstring)."""
    if not episodes:
        raise ValueError("build_batch needs at least one episode")
    lengths = np.array([ep.length for ep in episodes], np.int64)
    row0 = np.concatenate([[0], np.cumsum(lengths + 1)])
    step0 = np.concatenate([[0], np.cumsum(lengths)])
    ready = np.concatenate([ep.ready for ep in episodes])
    n_points, n_own = batch_kernels.layout(ready, row0)
    keep = np.flatnonzero(n_points > 1)  # at least one complete joint segment; the others are not trainable
    if not keep.size:
        raise ValueError("no episode has a complete joint segment; nothing to train on")
    E = keep.size
    N, D = episodes[0].obs.shape[1:]
    P = int(n_points[keep].max())
    K = P - 1
    M = max(int(n_own[:, keep].max()), 1)
    has_mask = episodes[0].action_mask is not None
    A = episodes[0].action_mask.shape[-1] if has_mask else 0
    mask = np.concatenate([ep.action_mask for ep in episodes]) if has_mask else np.zeros((1, N, 0), np.int8)

    point_obs = np.zeros((E, P, N, D), np.float32)
    point_start = np.zeros((E, P, N), bool)
    point_time = np.zeros((E, P), np.int64)
    point_valid = np.zeros((E, P), bool)
    seg_reward = np.zeros((E, K), np.float64)
    seg_len = np.zeros((E, K), np.int64)
    seg_start = np.zeros((E, K), np.int64)
    terminated = np.zeros(E, bool)
    a_obs = np.zeros((N, E, M, D), np.float32)
    a_act = np.zeros((N, E, M), np.int64)
    a_time = np.zeros((N, E, M), np.int64)
    a_seg = np.zeros((N, E, M), np.int64)
    a_end_seg = np.zeros((N, E, M), np.int64)
    a_end = np.zeros((N, E, M), np.int64)
    a_rew = np.zeros((N, E, M), np.float64)
    a_len = np.zeros((N, E, M), np.int64)
    a_valid = np.zeros((N, E, M), bool)
    a_mask = np.zeros((N, E, M, A), bool)
    consistent = batch_kernels.fill(
        ready, np.concatenate([ep.obs for ep in episodes]).astype(np.float32, copy=False),
        np.concatenate([ep.actions for ep in episodes]).astype(np.int64, copy=False),
        np.concatenate([ep.reward for ep in episodes]).astype(np.float64, copy=False), mask,
        np.array([ep.terminated for ep in episodes]), row0, step0, keep, float(gamma),
        point_obs, point_start, point_time, point_valid, seg_reward, seg_len, seg_start, terminated,
        a_obs, a_act, a_time, a_seg, a_end_seg, a_end, a_rew, a_len, a_valid, a_mask)
    if not consistent:
        raise ValueError("a ready agent's recorded action is -1; the buffer was fed inconsistent ready flags")

    def t(x: np.ndarray) -> torch.Tensor:
        return torch.from_numpy(x).to(device)

    return Batch(
        point_obs=t(point_obs), point_start=t(point_start), point_time=t(point_time), point_valid=t(point_valid),
        seg_reward=t(seg_reward), seg_len=t(seg_len), seg_valid=t(point_valid[:, 1:].copy()),
        seg_start_step=t(seg_start), terminated=t(terminated),
        agent_obs=t(a_obs), agent_action=t(a_act), agent_time=t(a_time), agent_seg=t(a_seg),
        agent_end_seg=t(a_end_seg), agent_end_step=t(a_end), agent_reward=t(a_rew), agent_len=t(a_len),
        agent_valid=t(a_valid), agent_mask=t(a_mask) if has_mask else None,
    )
