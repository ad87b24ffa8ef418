"""Trained teams as policies outside the trainer: load an actor file, ``reset()``, ``act()``.

A policy drives the agents of one env: ``act(observations, infos)`` takes PettingZoo's dicts
and returns an action for every ready agent (``infos[agent]["macro_ready"]``), so it plugs
into a plain PettingZoo loop; ``act_batch`` does the same for ``B`` copies of a batched core.
Call ``act`` at every micro-step (it counts them: the actors' time embedding reads the step).
Each agent's GRU advances only on its own new macro-observations, as in training.

Policy files (read by :func:`load_policy`): an actor checkpoint (``checkpoints/best.pt``, a zoo
entry; made by :func:`actor_checkpoint`) or a run's full ``checkpoints/last.pt``. Both carry
``meta`` (env, algorithm, the algo and env configs) from which the actor is rebuilt with the
trainer's own factory. Actions are sampled from the policy at eps = 0 (the paper's
evaluation protocol) or taken greedily (``greedy=True``).
"""

from __future__ import annotations

import pickle
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import torch
from omegaconf import OmegaConf

from macmarl.checkpoint import FORMAT
from macmarl.networks.actor import MASKED_LOGIT, StackedActor, mixed_probs

ACTOR_KIND = "actor"


class PolicyError(ValueError):
    """A policy file or source that cannot be used (the message names the problem)."""


def actor_checkpoint(actor: StackedActor, meta: Mapping[str, Any], config: Mapping[str, Any], timesteps: int,
                     returns: np.ndarray) -> dict[str, Any]:
    """The payload of an actor file (``best.pt``): weights, run identity, the evaluation it scored."""
    returns = np.asarray(returns, dtype=np.float64)
    se = float(returns.std(ddof=1) / np.sqrt(returns.size)) if returns.size > 1 else 0.0
    return {
        "kind": ACTOR_KIND, "meta": dict(meta), "config": dict(config), "env": meta["env"],
        "actor": {k: v.detach().clone() for k, v in actor.state_dict().items()},
        "timesteps": int(timesteps), "return_mean": float(returns.mean()), "return_se": se,
        "episodes": int(returns.size),
    }


def read_policy_file(path: str | Path) -> dict[str, Any]:
    """The payload of an actor file or a full checkpoint, checked; raises :class:`PolicyError`."""
    path = Path(path)
    if not path.is_file():
        raise PolicyError(f"{path}: no such checkpoint file")
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError:
        data = None  # a full last.pt pickles env cores: only trusted run files get here
    except Exception as exc:  # noqa: BLE001 - a truncated or foreign file
        raise PolicyError(f"{path} is corrupt or not a torch checkpoint ({type(exc).__name__})") from None
    if data is None:
        try:
            data = torch.load(path, map_location="cpu", weights_only=False)
        except Exception as exc:  # noqa: BLE001
            reason = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
            raise PolicyError(f"{path} is corrupt or not a torch checkpoint ({type(exc).__name__}: {reason})") from None
    if not isinstance(data, dict) or "format" not in data:
        raise PolicyError(f"{path} is not a macmarl checkpoint")
    if data["format"] != FORMAT:
        raise PolicyError(f"{path} was written by an incompatible macmarl version (format {data['format']!r}; "
                          f"this version reads {FORMAT!r})")
    state = data.get("actor") if data.get("kind") == ACTOR_KIND else data.get("learner", {}).get("actor")
    meta = data.get("meta", {})
    missing = [k for k in ("env", "algo", "algo_config", "env_config", "n_agents", "obs_dim", "n_actions")
               if k not in meta]
    if state is None or missing:
        raise PolicyError(f"{path} holds no actor weights or lacks {missing or ['actor']}: "
                          "written by an incompatible macmarl version")
    return {**data, "actor": state}


def build_actor(meta: Mapping[str, Any], state: Mapping[str, torch.Tensor] | None = None,
                source: str = "checkpoint") -> StackedActor:
    """The actor the trainer builds for ``meta``, with ``state`` loaded (torch's global RNG untouched)."""
    from macmarl.algorithms import build_learner

    algo, env = OmegaConf.create(dict(meta["algo_config"])), meta["env_config"]
    with torch.random.fork_rng(devices=[]):
        learner = build_learner(algo, int(meta["n_agents"]), int(meta["obs_dim"]), int(meta["n_actions"]),
                                int(env["max_len"]), float(env["gamma"]))
    actor = learner.actor
    if state is not None:
        try:
            actor.load_state_dict(state)
        except RuntimeError as exc:
            first = str(exc).strip().splitlines()
            raise PolicyError(f"{source}: actor weights do not fit this macmarl version's {meta['algo']} actor "
                              f"({' '.join(first[1:2]) or first[0]})") from None
    return actor.eval()


def _sample(probs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """One draw per row of ``probs [..., A]`` by inverse CDF (the runner's sampling rule)."""
    cdf = np.cumsum(probs, axis=-1)
    u = rng.random(cdf.shape[:-1]) * cdf[..., -1]
    return np.minimum((cdf < u[..., None]).sum(-1), probs.shape[-1] - 1)


class TeamPolicy:
    """Acts for every agent of one env; subclasses give the logits (see the module docstring)."""

    def __init__(self, env: str, n_agents: int, obs_dim: int, n_actions: int, *, greedy: bool = False,
                 seed: int | None = None):
        self.env, self.n_agents, self.obs_dim, self.n_actions = env, int(n_agents), int(obs_dim), int(n_actions)
        self.agents = [f"agent_{i}" for i in range(self.n_agents)]
        self.greedy = bool(greedy)
        self.rng = np.random.default_rng(seed)
        self.reset()

    def reset(self, num_envs: int = 1, seed: int | None = None) -> None:
        """Start new episodes in ``num_envs`` copies (``seed`` reseeds the action sampling)."""
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        self._t = np.zeros(int(num_envs), np.int64)
        self._reset_state(int(num_envs))

    def _reset_state(self, num_envs: int) -> None:
        pass

    def _logits(self, obs: torch.Tensor, time: torch.Tensor, ready: torch.Tensor) -> torch.Tensor:
        """``obs [N, B, D]``, ``time [N, B]``, ``ready [N, B]`` -> logits ``[N, B, A]``."""
        raise NotImplementedError

    @torch.no_grad()
    def act_batch(self, obs: np.ndarray, ready: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
        """Joint actions ``[B, N]`` (-1 for busy agents) for ``obs [B, N, D]``, ``ready [B, N]``,
        ``mask [B, N, A]`` (available actions; None: all)."""
        ready = np.asarray(ready, bool)
        if ready.shape != (self._t.size, self.n_agents):
            raise ValueError(f"ready has shape {ready.shape}; this policy was reset for {self._t.size} copies of "
                             f"{self.n_agents} agents: call reset(num_envs) first")
        actions = np.full(ready.shape, -1, np.int64)
        if ready.any():
            obs_t = torch.as_tensor(np.asarray(obs, np.float32)).transpose(0, 1)
            time = torch.from_numpy(self._t + 1)[None, :].expand(self.n_agents, -1)
            logits = self._logits(obs_t, time, torch.from_numpy(ready.T.copy()))
            mask_t = None if mask is None else torch.from_numpy(np.asarray(mask).transpose(1, 0, 2) > 0)
            if self.greedy:
                chosen = (logits if mask_t is None else logits.masked_fill(~mask_t, MASKED_LOGIT)).argmax(-1).numpy()
            else:
                chosen = _sample(mixed_probs(logits, 0.0, mask_t).numpy(), self.rng)
            actions = np.where(ready, chosen.T, -1)
        self._t += 1
        return actions

    def act(self, observations: Mapping[str, np.ndarray], infos: Mapping[str, Mapping[str, Any]]) -> dict[str, int]:
        """``{agent: action}`` for the ready agents of one env (PettingZoo's dicts in)."""
        if self._t.size != 1:
            self.reset()
        lost = [a for a in self.agents if a not in observations or a not in infos]
        if lost:
            raise ValueError(f"{self.env} policy: no observation/info for {lost} (agents are {self.agents})")
        obs = np.stack([np.asarray(observations[a], np.float32) for a in self.agents])
        if obs.shape != (self.n_agents, self.obs_dim):
            raise ValueError(f"{self.env} policy: observations have shape {obs.shape[1:]}, expected ({self.obs_dim},)")
        ready = np.array([bool(infos[a].get("macro_ready", True)) for a in self.agents])
        masks = [infos[a].get("action_mask") for a in self.agents]
        mask = None if any(m is None for m in masks) else np.stack(masks)[None]
        joint = self.act_batch(obs[None], ready[None], mask)[0]
        return {a: int(joint[i]) for i, a in enumerate(self.agents) if ready[i]}


class ActorPolicy(TeamPolicy):
    """A trained team: the stacked actor of a checkpoint (``info`` holds where it came from)."""

    def __init__(self, actor: StackedActor, env: str, obs_dim: int, max_steps: int, *, greedy: bool = False,
                 seed: int | None = None, info: Mapping[str, Any] | None = None):
        self.actor = actor
        self.max_steps = int(max_steps)  # the episode limit it was trained for (its time embedding's range)
        self.info = dict(info or {})
        super().__init__(env, actor.n_agents, obs_dim, actor.n_actions, greedy=greedy, seed=seed)

    def _reset_state(self, num_envs: int) -> None:
        self._h = self.actor.initial_state(num_envs)

    def _logits(self, obs: torch.Tensor, time: torch.Tensor, ready: torch.Tensor) -> torch.Tensor:
        if int(self._t.max()) >= self.max_steps:
            raise ValueError(f"{self.env} policy: step {int(self._t.max()) + 1} of an episode, beyond the "
                             f"{self.max_steps} it was trained for: call reset() at the start of every episode")
        logits, h_new = self.actor.step(obs, time, self._h)
        self._h = torch.where(ready[..., None], h_new, self._h)
        return logits


class RandomPolicy(TeamPolicy):
    """Uniform over each agent's available actions (the baseline drawn when there is no checkpoint)."""

    def _logits(self, obs: torch.Tensor, time: torch.Tensor, ready: torch.Tensor) -> torch.Tensor:
        return torch.zeros(self.n_agents, obs.shape[1], self.n_actions)


def policy_from_payload(data: Mapping[str, Any], *, greedy: bool = False, seed: int | None = None,
                        source: str = "checkpoint", info: Mapping[str, Any] | None = None) -> ActorPolicy:
    """An :class:`ActorPolicy` from a checked payload (:func:`read_policy_file`)."""
    meta = data["meta"]
    actor = build_actor(meta, data["actor"], source)
    details = {k: data[k] for k in ("timesteps", "return_mean", "return_se", "episodes") if k in data}
    return ActorPolicy(actor, str(meta["env"]), int(meta["obs_dim"]), int(meta["env_config"]["max_len"]),
                       greedy=greedy, seed=seed,
                       info={"source": source, "algo": meta["algo"], "seed": meta.get("seed"),
                             "env_config": dict(meta["env_config"]), **details, **dict(info or {})})


def load_policy(path: str | Path, *, greedy: bool = False, seed: int | None = None) -> ActorPolicy:
    """The team of an actor file or full checkpoint at ``path``."""
    return policy_from_payload(read_policy_file(path), greedy=greedy, seed=seed, source=str(path))
