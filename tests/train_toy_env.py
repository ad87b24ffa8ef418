"""A tiny asynchronous toy core for the training tests (not a benchmark).

``N`` agents, observation ``[own progress, phase one-hot(2), last action / A]``; each
macro-action lasts ``1 + (action % 3)`` micro-steps plus a random extra step; the team
gets +1 whenever an agent finishes action 0 and -0.1 per step; the episode terminates
after ``goal`` finished action-0s (or is truncated by ``max_cycles``).
"""

from __future__ import annotations

import numpy as np

from macmarl_envs.core import VecEnvCore


class ToyMacroCore(VecEnvCore):
    name = "toy"

    def __init__(self, num_envs: int = 1, max_cycles: int = 20, autoreset: bool = True, n_agents: int = 2,
                 n_actions: int = 3, goal: int = 4, masked: bool = False):
        self.n_agents, self.n_actions, self.obs_dim, self.state_dim = n_agents, n_actions, 4, 1
        self.goal, self.masked = goal, masked
        super().__init__(num_envs, max_cycles, autoreset)
        self._left = np.zeros((num_envs, n_agents), np.int64)
        self._score = np.zeros(num_envs, np.int64)

    def _reset_envs(self, idx, options):
        self._left[idx] = 0
        self._score[idx] = 0
        self._obs[idx] = 0.0
        self._obs[idx, :, 1] = 1.0

    def _step(self, actions):
        B = self.num_envs
        start = self._ready & (actions >= 0)
        extra = np.stack([self._rngs[b].integers(0, 2, self.n_agents) for b in range(B)])
        self._left = np.where(start, 1 + actions % 3 + extra, self._left)
        self._cur_macro = np.where(start, actions, self._cur_macro)
        self._left -= 1
        finished = self._left <= 0
        reward = -0.1 + ((self._cur_macro == 0) & finished).sum(1).astype(np.float64)
        self._score += ((self._cur_macro == 0) & finished).sum(1)
        self._ready = finished
        self._obs[:, :, 0] = np.where(finished, self._score[:, None] / self.goal, self._obs[:, :, 0])
        self._obs[:, :, 1] = np.where(finished, (self._t[:, None] % 2 == 0), self._obs[:, :, 1])
        self._obs[:, :, 2] = np.where(finished, (self._t[:, None] % 2 == 1), self._obs[:, :, 2])
        self._obs[:, :, 3] = np.where(finished, self._cur_macro / self.n_actions, self._obs[:, :, 3])
        return reward, self._score >= self.goal

    def action_mask(self):
        mask = np.ones((self.num_envs, self.n_agents, self.n_actions), np.int8)
        if self.masked:
            mask[:, :, -1] = 0  # the last action is never available
        return mask

    def state(self):
        return self._score[:, None].astype(np.float32)

    def render_frame(self, index=0, mode="ansi"):
        return f"toy score {self._score[index]}"
