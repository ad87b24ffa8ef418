"""Checks that an env follows the macmarl contract before a wrapper relies on it.

The ready-only views need ``infos[agent]`` to carry ``macro_ready`` (and, for masks,
``action_mask``). A plain micro-action PettingZoo env has neither: it needs
:class:`~macmarl_envs.wrappers.macro_action.MacroActionWrapper` first. The checks raise one
``TypeError`` / ``ValueError`` line naming what is missing.
"""

from __future__ import annotations

from typing import Any

CONTRACT_INFO_KEYS = ("macro_ready", "cur_macro", "action_mask")

_HINT = ("it is not a macmarl-contract env; wrap a micro-action env with "
         "macmarl_envs.wrappers.MacroActionWrapper(env, macro_actions) first")


def check_parallel_env(env: Any, wrapper: str) -> None:
    """Raise ``TypeError`` if ``env`` is an AEC env, or lacks the PettingZoo ``ParallelEnv`` methods a
    wrapper uses. An AEC env has every one of those attributes, so it is recognised by its class."""
    from pettingzoo.utils.env import AECEnv

    if isinstance(env, AECEnv):
        raise TypeError(f"{wrapper} needs a PettingZoo ParallelEnv; {type(env).__name__} is an AEC env (one agent "
                        "acts per step): convert it with pettingzoo.utils.aec_to_parallel(env) first")
    missing = [name for name in ("possible_agents", "reset", "step", "observation_space", "action_space")
               if not hasattr(env, name)]
    if missing:
        raise TypeError(f"{wrapper} needs a PettingZoo ParallelEnv; {type(env).__name__} has no "
                        f"{', '.join(missing)} (an AEC env? use pettingzoo.utils.aec_to_parallel first)")


def check_contract_infos(infos: dict[str, dict[str, Any]], agents: list[str], wrapper: str,
                         keys: tuple[str, ...] = ("macro_ready",)) -> None:
    """Raise ``ValueError`` naming the first agent whose info lacks one of ``keys``."""
    for agent in agents:
        info = infos.get(agent) if infos else None
        if info is None:
            raise ValueError(f"{wrapper}: the env returned no info for {agent!r}; {_HINT}")
        absent = [k for k in keys if k not in info]
        if absent:
            raise ValueError(f"{wrapper}: infos[{agent!r}] has no {', '.join(map(repr, absent))} "
                             f"(keys: {sorted(info)}); {_HINT}")
