"""``OvercookedEnv``: the PettingZoo ParallelEnv of Overcooked, a view over the core with B=1."""

from __future__ import annotations

from typing import Any, Mapping, Sequence

import numpy as np

from macmarl_envs.overcooked.core import OvercookedCore
from macmarl_envs.parallel import MacroParallelEnv


class OvercookedEnv(MacroParallelEnv):
    """One Overcooked configuration as a PettingZoo ``ParallelEnv`` (see the package docstring).

    The arguments are those of :class:`~macmarl_envs.overcooked.core.OvercookedCore`;
    defaults reproduce the paper. ``reset(options={"layout": rows})`` starts an episode from
    an ASCII map. Besides the contract's entries, ``infos[agent]`` carries ``ready`` (the same
    flag as ``macro_ready``, the spec's name) and ``primitive`` (the primitive action the agent
    executed in the step, -1 after reset).
    """

    def __init__(
        self,
        family: str = "small",
        map_type: str = "A",
        rand: bool = False,
        micro: bool = False,
        max_cycles: int | None = None,
        render_mode: str | None = None,
        layout: Sequence[str] | str | None = None,
        task: int = 6,
        rewards: Mapping[str, float] | None = None,
        unchopped_start: bool = False,
        legacy_rand: bool = False,
    ):
        core = OvercookedCore(
            num_envs=1,
            max_cycles=max_cycles,
            autoreset=False,
            family=family,
            map_type=map_type,
            rand=rand,
            micro=micro,
            layout=layout,
            task=task,
            rewards=rewards,
            unchopped_start=unchopped_start,
            legacy_rand=legacy_rand,
        )
        super().__init__(core, render_mode=render_mode)

    def observation_bounds(self) -> tuple[float, float]:
        return 0.0, 1.0

    def state_bounds(self) -> tuple[float, float]:
        return 0.0, 1.0

    def _infos(self, ready: np.ndarray, cur_macro: np.ndarray) -> dict[str, dict[str, Any]]:
        infos = super()._infos(ready, cur_macro)
        executed = self.core.kitchen.primitive[0]
        for i, info in enumerate(infos.values()):
            info["ready"] = info["macro_ready"]
            info["primitive"] = int(executed[i])
        return infos
