"""``BoxPushingEnv``: the PettingZoo ParallelEnv of BoxPushing, a view over the core with B=1."""

from __future__ import annotations

import numpy as np

from macmarl_envs.boxpushing.core import BoxPushingCore
from macmarl_envs.parallel import MacroParallelEnv


class BoxPushingEnv(MacroParallelEnv):
    """BoxPushing-``size`` as a PettingZoo ``ParallelEnv`` (see the package docstring).

    ``micro=True`` gives the primitive-action env (4 actions) instead of the macro-action
    env (8 actions). The other arguments are those of
    :class:`~macmarl_envs.boxpushing.core.BoxPushingCore`; defaults reproduce the paper.
    """

    def __init__(
        self,
        size: int = 10,
        micro: bool = False,
        max_cycles: int = 100,
        render_mode: str | None = None,
        big_box_reward: float = 300.0,
        small_box_reward: float = 20.0,
        penalty: float = -10.0,
        step_reward: float = -0.1,
        random_init: bool = False,
        fix_planner_obstacles: bool = False,
        fix_joint_push_position: bool = False,
        fix_sticky_micro_push: bool = False,
    ):
        core = BoxPushingCore(
            num_envs=1,
            size=size,
            micro=micro,
            max_cycles=max_cycles,
            autoreset=False,
            big_box_reward=big_box_reward,
            small_box_reward=small_box_reward,
            penalty=penalty,
            step_reward=step_reward,
            random_init=random_init,
            fix_planner_obstacles=fix_planner_obstacles,
            fix_joint_push_position=fix_joint_push_position,
            fix_sticky_micro_push=fix_sticky_micro_push,
        )
        super().__init__(core, render_mode=render_mode)

    def observation_bounds(self) -> tuple[float, float]:
        return 0.0, 1.0

    def state_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        # Agents can leave the grid (quirks Q2, Q14) by at most one cell per micro-step.
        core = self.core
        n, reach = float(core.size), float(core.max_cycles + 1)
        low = np.full(core.state_dim, (0.5 - reach) / n, dtype=np.float32)
        high = np.full(core.state_dim, (n - 0.5 + reach) / n, dtype=np.float32)
        for i in range(core.n_agents):
            low[6 * i + 2 : 6 * i + 6] = 0.0
            high[6 * i + 2 : 6 * i + 6] = 1.0
        return low, high
