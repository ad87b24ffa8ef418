"""Wrappers over PettingZoo ParallelEnvs: ready-only views and macro-actions for any env.

* :class:`ReadyOnlyParallelEnv`: only agents whose macro-action has ended appear (RLlib's and
  AgileRL's convention for inactive agents), rewards summed until their next observation.
* :func:`ready_aec`: an AEC env whose ``agent_iter()`` yields only ready agents.
* :class:`MacroActionWrapper`: options (initiation test, micro-policy, termination test) over a
  micro-action env, giving the macmarl contract (``macro_ready``, ``cur_macro``, ``action_mask``).
* :mod:`macmarl_envs.wrappers.mpe`: MPE2's ``simple_spread`` with "go to landmark k" options.
"""

from macmarl_envs.wrappers.macro_action import MacroAction, MacroActionWrapper, OptionContext
from macmarl_envs.wrappers.ready_aec import ReadyAECEnv, ready_aec
from macmarl_envs.wrappers.ready_only import ReadyOnlyParallelEnv

__all__ = ["MacroAction", "MacroActionWrapper", "OptionContext", "ReadyAECEnv", "ReadyOnlyParallelEnv", "ready_aec"]
