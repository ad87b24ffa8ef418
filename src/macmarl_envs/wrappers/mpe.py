"""MPE2's ``simple_spread`` with "go to landmark k" macro-actions, registered as ``mpe_spread3`` (needs ``pip install mpe2``).

The demonstration of :class:`~macmarl_envs.wrappers.macro_action.MacroActionWrapper` on an env
written elsewhere. In ``simple_spread_v4`` (discrete actions: 0 no-op, 1 -x, 2 +x, 3 -y,
4 +y) an agent observes its velocity (0:2), position (2:4), the landmarks' positions relative
to it (4:4+2N), the other agents' and the communication channel. Each agent gets N + 1
options:

* ``goto_k`` (k < N): a proportional velocity controller toward landmark k. It may start when
  the agent is not already on the landmark; it ends when the agent is within ``reach`` of it
  (MPE counts a landmark as occupied under 0.1).
* ``stay``: the no-op for one micro-step, always available.

The team reward is MPE's per-agent reward averaged over the agents (its ``local_ratio`` mix of
the shared coverage term and the agent's own collisions).
"""

from __future__ import annotations

from functools import partial
from typing import Any

import numpy as np

from macmarl_envs.adapter import ParallelEnvCore
from macmarl_envs.registry import EnvEntry, register_env
from macmarl_envs.wrappers.macro_action import MacroAction, MacroActionWrapper, OptionContext

REACH = 0.1
_GAIN = 4.0  # desired speed per unit of distance to the landmark


def _landmark_delta(obs: np.ndarray, k: int) -> np.ndarray:
    return np.asarray(obs[4 + 2 * k: 6 + 2 * k], dtype=np.float64)


def _goto(ctx: OptionContext, k: int) -> int:
    obs = np.asarray(ctx.obs)
    error = _GAIN * _landmark_delta(obs, k) - obs[0:2]
    axis = int(np.argmax(np.abs(error)))
    return 1 + 2 * axis + int(error[axis] > 0)  # 1/2: -x/+x, 3/4: -y/+y


def _at(ctx: OptionContext, k: int) -> bool:
    return bool(np.linalg.norm(_landmark_delta(np.asarray(ctx.obs), k)) < REACH)


def _not_at(ctx: OptionContext, k: int) -> bool:
    return not _at(ctx, k)


def _noop(ctx: OptionContext) -> int:
    return 0


def landmark_macro_actions(n_landmarks: int, max_steps: int | None = None) -> list[MacroAction]:
    """``goto_0 .. goto_{n-1}`` and ``stay`` for a ``simple_spread`` agent."""
    # functools.partial of module functions keeps the env picklable (checkpoints, subprocess vector envs).
    macros = [MacroAction(f"goto_{k}", partial(_goto, k=k), done=partial(_at, k=k), can_start=partial(_not_at, k=k),
                          max_steps=max_steps)
              for k in range(n_landmarks)]
    return macros + [MacroAction("stay", _noop)]


def spread_macro_env(N: int = 3, max_cycles: int = 25, local_ratio: float = 0.5, **kwargs: Any) -> MacroActionWrapper:
    """``mpe2.simple_spread_v4.parallel_env`` (discrete actions) with the landmark macro-actions."""
    try:
        from mpe2 import simple_spread_v4
    except ImportError as exc:  # an optional dependency
        raise ImportError("spread_macro_env needs MPE2: pip install -e '.[mpe]'") from exc
    env = simple_spread_v4.parallel_env(N=N, max_cycles=max_cycles, local_ratio=local_ratio,
                                        continuous_actions=False, **kwargs)
    return MacroActionWrapper(env, landmark_macro_actions(N))


def spread_macro_core(num_envs: int = 1, max_cycles: int = 25, autoreset: bool = True, **kwargs: Any):
    """``num_envs`` copies of :func:`spread_macro_env` as one batched core (what ``make_vec`` returns)."""
    return ParallelEnvCore(partial(spread_macro_env, max_cycles=max_cycles, **kwargs), num_envs,
                           max_cycles=max_cycles, autoreset=autoreset)


register_env(EnvEntry(name="mpe_spread3", vec_factory=spread_macro_core, parallel_factory=spread_macro_env,
                      kwargs={"N": 3}, max_cycles=25, family="mpe",
                      description="MPE2 simple_spread, 3 agents, landmark macro-actions (needs the [mpe] extra)"))
