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

from pathlib import Path
from typing import Any, Mapping

import numpy as np
import torch
from omegaconf import OmegaConf

from macmarl.checkpoint import CheckpointError, load_file
from macmarl.networks.actor import StackedActor
from macmarl.networks.fused_actor import FusedActorStep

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


def read_policy_file(path: str | Path, *, trust: bool = False) -> dict[str, Any]:
    """The payload of an actor file or a full checkpoint, checked; raises :class:`PolicyError`.

    The file is loaded with ``weights_only=True`` (:func:`macmarl.checkpoint.load_file`): one that
    pickles Python objects, which could run code, is refused unless ``trust=True``.
    """
    try:
        data = load_file(path, trust=trust)
    except CheckpointError as exc:
        raise PolicyError(str(exc)) from None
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
    from macmarl.config import AlgoConfig

    # over the schema's defaults: a file written before an option existed holds no value for it
    algo = OmegaConf.merge(OmegaConf.structured(AlgoConfig), dict(meta["algo_config"]))
    env = meta["env_config"]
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


def _sample_uniform(mask: np.ndarray | None, shape: tuple[int, int, int], u: np.ndarray) -> np.ndarray:
    """One inverse-CDF draw per row from the uniform over each row's available actions (``u [N, B]``)."""
    probs = np.ones(shape, np.float32) if mask is None else (mask > 0).astype(np.float32)
    cdf = np.cumsum(probs, axis=-1)
    return np.minimum((cdf < (u * cdf[..., -1])[..., None]).sum(-1), shape[-1] - 1)


class TeamPolicy:
    """Acts for every agent of one env; subclasses choose the actions (see the module docstring).

    Sampled actions take one uniform draw ``[N, B]`` from :attr:`rng` per call with a ready
    agent, as the training runner does.
    """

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

    def _choose(self, obs: np.ndarray, time: np.ndarray, ready: np.ndarray, mask: np.ndarray | None,
                u: np.ndarray) -> np.ndarray:
        """Actions ``[B, N]`` for ``obs [B, N, D]``, ``time [B]`` (1-based), ``ready [B, N]``, ``mask [B, N, A]``
        and uniforms ``u [N, B]`` (zeros when greedy); advances the ready agents' state."""
        raise NotImplementedError

    def act_batch(self, obs: np.ndarray, ready: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
        """Joint actions ``[B, N]`` (-1 for busy agents) for ``obs [B, N, D]``, ``ready [B, N]``,
        ``mask [B, N, A]`` (available actions; None: all)."""
        ready = np.asarray(ready, bool)
        if ready.shape != (self._t.size, self.n_agents):
            raise ValueError(f"ready has shape {ready.shape}; this policy was reset for {self._t.size} copies of "
                             f"{self.n_agents} agents: call reset(num_envs) first")
        actions = np.full(ready.shape, -1, np.int64)
        if ready.any():
            u = np.zeros((self.n_agents, self._t.size)) if self.greedy else self.rng.random((self.n_agents, self._t.size))
            mask = None if mask is None else np.asarray(mask, np.int8)
            chosen = self._choose(np.asarray(obs, np.float32), self._t + 1, ready, mask, u)
            actions = np.where(ready, chosen, -1)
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
    """A trained team: the stacked actor of a checkpoint (``info`` holds where it came from).

    It acts through the training runner's kernel (:class:`~macmarl.networks.fused_actor.FusedActorStep`)
    at eps = 0, so on the same uniforms it takes the runner's actions; ``greedy`` takes the most
    likely available action of the kernel's probabilities instead.
    """

    def __init__(self, actor: StackedActor, env: str, obs_dim: int, max_steps: int, *, greedy: bool = False,
                 seed: int | None = None, info: Mapping[str, Any] | None = None):
        self.actor = actor
        self._fused = FusedActorStep(actor)
        self.max_steps = int(max_steps)  # the episode limit it was trained for (its time embedding's range)
        self.info = dict(info or {})
        super().__init__(env, actor.n_agents, obs_dim, actor.n_actions, greedy=greedy, seed=seed)

    def _reset_state(self, num_envs: int) -> None:
        self._h = np.zeros((self.n_agents, num_envs, self.actor.hidden), np.float32)

    def _choose(self, obs: np.ndarray, time: np.ndarray, ready: np.ndarray, mask: np.ndarray | None,
                u: np.ndarray) -> np.ndarray:
        if int(time.max()) > self.max_steps:
            raise ValueError(f"{self.env} policy: step {int(time.max())} of an episode, beyond the "
                             f"{self.max_steps} it was trained for: call reset() at the start of every episode")
        self._fused.refresh()  # the actor's parameters may have been replaced since the last call
        sampled = self._fused.step(obs, time, ready, mask, self._h, u, 0.0)
        return self._fused.probs.argmax(-1).T if self.greedy else sampled


class RandomPolicy(TeamPolicy):
    """Uniform over each agent's available actions (the baseline drawn when there is no checkpoint)."""

    def _choose(self, obs: np.ndarray, time: np.ndarray, ready: np.ndarray, mask: np.ndarray | None,
                u: np.ndarray) -> np.ndarray:
        shape = (self.n_agents, ready.shape[0], self.n_actions)
        if self.greedy:
            return np.zeros(ready.shape, np.int64) if mask is None else (mask > 0).argmax(-1)
        return _sample_uniform(None if mask is None else mask.transpose(1, 0, 2), shape, u).T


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


def load_policy(path: str | Path, *, greedy: bool = False, seed: int | None = None,
                trust: bool = False) -> ActorPolicy:
    """The team of an actor file or full checkpoint at ``path`` (``trust``: see :func:`read_policy_file`)."""
    return policy_from_payload(read_policy_file(path, trust=trust), greedy=greedy, seed=seed, source=str(path))
