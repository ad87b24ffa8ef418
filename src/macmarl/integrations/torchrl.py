"""TorchRL: a transform that exposes ``macro_ready`` as a bool key, and a ready-to-use env.

TorchRL's ``PettingZooWrapper`` passes a macmarl env's ``infos`` through as float32 under
``(group, "info", "macro_ready")`` and nothing reads them. :class:`MacroReady` adds the bool
``(group, "ready")`` (True where the agent's macro-action has just ended, i.e. where its next
action is read), at reset and at every step, with its spec, so that a loss can drop busy
agent-steps: ``loss = (per_sample * ready).sum() / ready.sum()``.

:func:`make_torchrl_env` builds ``PettingZooWrapper(macmarl_envs.make(name), use_mask=True)``
(action masks honoured) plus this transform, for every macmarl env name; TorchRL's own
``PettingZooEnv(task=...)`` cannot, because it never consults PettingZoo's registry.
"""

from __future__ import annotations

from typing import Any

import torch
from tensordict import TensorDictBase
from torchrl.data import Categorical, Composite
from torchrl.envs import PettingZooWrapper, TransformedEnv
from torchrl.envs.transforms import Transform

import macmarl_envs


class MacroReady(Transform):
    """Write bool ``(group, "ready")`` from ``(group, "info", "macro_ready")``."""

    def __init__(self, group: str = "agent"):
        super().__init__(in_keys=[(group, "info", "macro_ready")], out_keys=[(group, "ready")])
        self.group = group

    def _apply_transform(self, macro_ready: torch.Tensor) -> torch.Tensor:
        return macro_ready > 0.5

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        return self._call(tensordict_reset)

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        try:
            source = observation_spec[self.in_keys[0]]
        except KeyError as exc:
            raise KeyError(f"MacroReady: the env has no {self.in_keys[0]} key; is it a macmarl-contract env "
                           f"wrapped by PettingZooWrapper (group {self.group!r})?") from exc
        observation_spec[self.out_keys[0]] = Categorical(n=2, shape=source.shape, dtype=torch.bool,
                                                         device=source.device)
        return observation_spec


def make_torchrl_env(name: str, device: str = "cpu", **env_kwargs: Any) -> TransformedEnv:
    """A TorchRL env for macmarl env ``name``: action masks on, ``("agent", "ready")`` added."""
    base = PettingZooWrapper(env=macmarl_envs.make(name, **env_kwargs), use_mask=True,
                             categorical_actions=True, device=device)
    return TransformedEnv(base, MacroReady(group=next(iter(base.group_map))))
