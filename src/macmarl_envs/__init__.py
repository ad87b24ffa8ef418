"""macmarl_envs: macro-action MARL benchmarks (BoxPushing, Overcooked) as PettingZoo envs.

``make(name)`` returns a PettingZoo ``ParallelEnv``; ``make_vec(name, num_envs=B)`` the
batched core the learner steps; ``list_envs()`` every name. Importing this package also
registers every env in PettingZoo's registry as ``macmarl/<name>-v0``. No torch here.
"""

from macmarl_envs.core import StepResult, VecEnvCore
from macmarl_envs.parallel import MacroParallelEnv
from macmarl_envs.registry import EnvEntry, get_entry, list_envs, make, make_vec, register_env

# Env families register their names on import.
from macmarl_envs import boxpushing as _boxpushing  # noqa: E402,F401
from macmarl_envs import overcooked as _overcooked  # noqa: E402,F401
from macmarl_envs.wrappers import mpe as _mpe  # noqa: E402,F401  (MPE2 is imported only when the env is made)

__all__ = [
    "EnvEntry",
    "MacroParallelEnv",
    "StepResult",
    "VecEnvCore",
    "get_entry",
    "list_envs",
    "make",
    "make_vec",
    "register_env",
]
