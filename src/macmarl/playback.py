"""Play and record episodes of a team: batched evaluation episodes and one traced episode.

* :func:`evaluate_episodes` plays ``n`` episodes on ``n`` fresh env seeds (copy ``i`` of a
  batched core starts from seed ``seed + i``, exactly as a single env reset with that seed)
  and returns each one's return: the first episode of every copy counts, once.
* :func:`play_episode` plays one episode in the PettingZoo env and keeps what the pictures
  need (:class:`EpisodeTrace`): each agent's macro-action at every micro-step, the ready
  instants, the team rewards and, on request, the rendered frames.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

import macmarl_envs
from macmarl.policy import TeamPolicy
from macmarl.runner import has_action_masks

MAX_BATCH = 1024  # env copies stepped together; more episodes run in chunks


@dataclass
class EpisodeTrace:
    """One played episode, micro-step by micro-step (``T`` steps, ``N`` agents)."""

    env: str
    agents: list[str]
    action_names: tuple[str, ...]
    macro: np.ndarray  # [T, N] int: the macro-action each agent executed during step t + 1
    ready: np.ndarray  # [T + 1, N] bool: ready[0] at reset (all), ready[t] after step t
    rewards: np.ndarray  # [T] team reward of each step
    terminated: bool = False
    frames: dict[str, list[Any]] = field(default_factory=dict)  # render mode -> T + 1 frames (reset first)

    @property
    def length(self) -> int:
        return int(self.rewards.size)

    @property
    def total_return(self) -> float:
        return float(self.rewards.sum())

    def action_name(self, index: int) -> str:
        names = self.action_names
        return names[index] if 0 <= index < len(names) else str(index)


def play_episode(env: Any, policy: Any, seed: int, render: Sequence[str] = (),
                 max_steps: int | None = None) -> EpisodeTrace:
    """One episode of the macmarl ParallelEnv ``env`` from ``reset(seed=seed)`` (at most ``max_steps``
    micro-steps), rendered in the ``render`` modes; ``policy`` has ``reset()`` and ``act(obs, infos)``."""
    core = env.core
    obs, infos = env.reset(seed=seed)
    policy.reset()
    frames: dict[str, list[Any]] = {mode: [core.render_frame(0, mode)] for mode in render}
    macro, ready, rewards = [], [[infos[a]["macro_ready"] for a in env.possible_agents]], []
    terminated = False
    while env.agents and (max_steps is None or len(rewards) < max_steps):
        obs, rew, terms, _, infos = env.step(policy.act(obs, infos))
        macro.append([infos[a]["cur_macro"] for a in env.possible_agents])
        ready.append([infos[a]["macro_ready"] for a in env.possible_agents])
        rewards.append(rew[env.possible_agents[0]])
        terminated = bool(terms[env.possible_agents[0]])
        for mode in render:
            frames[mode].append(core.render_frame(0, mode))
    n = len(env.possible_agents)
    return EpisodeTrace(core.name, list(env.possible_agents), tuple(core.action_names),
                        np.asarray(macro, np.int64).reshape(-1, n), np.asarray(ready, bool),
                        np.asarray(rewards, np.float64), terminated, frames)


def evaluate_episodes(env_name: str, policy: TeamPolicy, n_episodes: int, seed: int, max_cycles: int | None = None,
                      env_kwargs: dict[str, Any] | None = None) -> np.ndarray:
    """Returns of ``n_episodes`` episodes, episode ``i`` from env seed ``seed + i`` (see the module docstring)."""
    if n_episodes < 1:
        raise ValueError(f"the number of episodes must be >= 1, got {n_episodes}")
    kwargs = dict(env_kwargs or {})
    if max_cycles is not None:
        kwargs["max_cycles"] = int(max_cycles)
    returns = []
    for start in range(0, n_episodes, MAX_BATCH):
        count = min(MAX_BATCH, n_episodes - start)
        core = macmarl_envs.make_vec(env_name, num_envs=count, **kwargs)
        returns.append(_first_episodes(core, policy, seed + start))
    return np.concatenate(returns)


def _first_episodes(core: Any, policy: TeamPolicy, seed: int) -> np.ndarray:
    obs, ready = core.reset(seed=seed)
    masked = has_action_masks(core)
    policy.reset(core.num_envs)
    ret = np.zeros(core.num_envs)
    live = np.ones(core.num_envs, bool)
    while live.any():  # copies that ended run on (auto-reset) unscored until the last one ends
        res = core.step(policy.act_batch(obs, ready, core.action_mask() if masked else None))
        ret += np.where(live, res.reward, 0.0)
        live &= ~(res.terminated | res.truncated)
        obs, ready = res.obs, res.ready
    return ret
