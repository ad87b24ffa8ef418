"""The batched BoxPushing core: B copies of the macro or micro env as arrays.

:class:`BoxPushingCore` owns the state arrays of B env copies, resets them (vectorised over
the copies being reset) and hands each micro-step to the compiled rules in
:mod:`macmarl_envs.boxpushing.rules`. The PettingZoo env is a view over this core with B=1.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from macmarl_envs.boxpushing import render, rules
from macmarl_envs.boxpushing.layout import BIG_BOX, N_AGENTS, N_BOXES, check_size, make_layout
from macmarl_envs.core import VecEnvCore

MACRO_ACTIONS = ("GT_SB0", "GT_SB1", "GT_BB0", "GT_BB1", "Push", "T_L", "T_R", "Stay")
MICRO_ACTIONS = ("Move_Forward", "Turn_L", "Turn_R", "Stay")
OBS_FIELDS = ("small_box_ahead", "big_box_ahead", "empty_ahead", "wall_ahead", "teammate_ahead")
OBS_DIM = len(OBS_FIELDS)
STATE_DIM = 6 * N_AGENTS + 2 * N_BOXES


def env_name(size: int, micro: bool) -> str:
    """Registered name of a configuration, e.g. ``bp10`` or ``bp6_micro``."""
    return f"bp{size}_micro" if micro else f"bp{size}"


class BoxPushingCore(VecEnvCore):
    """B copies of BoxPushing-``size`` (macro-actions, or primitive actions if ``micro``).

    Reward parameters default to the paper's runs. The ``fix_*`` flags switch off reference
    quirks (all off = faithful): ``fix_planner_obstacles`` makes move-to-waypoint avoid every
    box where it really is (Q1); ``fix_joint_push_position`` makes the joint big-box push
    require both agents to stand on their spots (Q3, macro env); ``fix_sticky_micro_push``
    clears the micro env's per-agent pushing flags every step (Q14). ``random_init`` draws
    the agents' start cells and orientations from each copy's own generator (spec 8).
    """

    n_agents = N_AGENTS
    obs_dim = OBS_DIM
    state_dim = STATE_DIM

    def __init__(
        self,
        num_envs: int = 1,
        size: int = 10,
        micro: bool = False,
        max_cycles: int = 100,
        autoreset: bool = True,
        big_box_reward: float = 300.0,
        small_box_reward: float = 20.0,
        penalty: float = -10.0,
        step_reward: float = -0.1,
        random_init: bool = False,
        fix_planner_obstacles: bool = False,
        fix_joint_push_position: bool = False,
        fix_sticky_micro_push: bool = False,
    ):
        self.size = check_size(size)
        self.micro = bool(micro)
        self.is_macro = not self.micro
        self.name = env_name(self.size, self.micro)
        self.action_names = MICRO_ACTIONS if self.micro else MACRO_ACTIONS
        self.n_actions = len(self.action_names)
        self.big_box_reward = _finite_float("big_box_reward", big_box_reward)
        self.small_box_reward = _finite_float("small_box_reward", small_box_reward)
        self.penalty = _finite_float("penalty", penalty)
        self.step_reward = _finite_float("step_reward", step_reward)
        self.random_init = bool(random_init)
        self.fix_planner_obstacles = bool(fix_planner_obstacles)
        self.fix_joint_push_position = bool(fix_joint_push_position)
        self.fix_sticky_micro_push = bool(fix_sticky_micro_push)
        self.layout = make_layout(self.size)
        super().__init__(num_envs=num_envs, max_cycles=max_cycles, autoreset=autoreset)
        B = self.num_envs
        self._pos = np.zeros((B, N_AGENTS, 2), dtype=np.int64)
        self._ori = np.zeros((B, N_AGENTS), dtype=np.int64)
        self._last_wp = np.full((B, N_AGENTS), -1, dtype=np.int64)
        self._pushing = np.zeros((B, N_AGENTS), dtype=bool)
        self._big_pushing = np.zeros(B, dtype=bool)
        self._box = np.zeros((B, N_BOXES, 2), dtype=np.int64)
        self._reward = np.zeros(B, dtype=np.float64)
        self._terminated = np.zeros(B, dtype=bool)

    # ------------------------------------------------------------------ VecEnvCore hooks
    def _reset_envs(self, idx: np.ndarray, options: dict[str, Any] | None) -> None:
        idx = np.ascontiguousarray(idx, dtype=np.int64)
        lay = self.layout
        # The reference hard-codes the macro reset view as "empty ahead" (Q8); computing it
        # gives exactly that on the fixed layouts and stays right under random starts.
        rules.reset_envs(
            idx, self._pos, self._ori, self._last_wp, self._pushing, self._big_pushing, self._box,
            self._obs, lay.agent_cells, lay.agent_orientations, lay.box_cells, self.size,
        )
        if self.random_init:
            self._draw_random_starts(idx)
            rules.observe_envs(idx, self._pos, self._ori, self._box, self._obs, self.size)

    def _draw_random_starts(self, idx: np.ndarray) -> None:
        n = self.size
        for b in idx:
            rng = self.rng(int(b))
            self._ori[b] = rng.integers(0, 4, size=N_AGENTS)
            self._pos[b, :, 0] = rng.integers(0, n, size=N_AGENTS)
            self._pos[b, :, 1] = rng.integers(0, n // 2 - 1, size=N_AGENTS)

    def _step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        common = (self.size, self.small_box_reward, self.big_box_reward, self.penalty, self.step_reward)
        if self.micro:
            rules.micro_step(
                actions, self._pos, self._ori, self._pushing, self._big_pushing, self._box,
                self._ready, self._cur_macro, self._obs, *common, self.fix_sticky_micro_push,
                self._reward, self._terminated,
            )
        else:
            rules.macro_step(
                actions, self._pos, self._ori, self._last_wp, self._pushing, self._big_pushing,
                self._box, self._ready, self._cur_macro, self._obs, self.layout.waypoints, *common,
                self.fix_planner_obstacles, self.fix_joint_push_position, self._reward, self._terminated,
            )
        return self._reward.copy(), self._terminated.copy()

    def state(self, dtype: type = np.float32) -> np.ndarray:
        """``[B, 18]`` global state (spec 5.3); ``dtype=np.float64`` matches the reference exactly."""
        n = float(self.size)
        B = self.num_envs
        out = np.empty((B, STATE_DIM), dtype=np.float64)
        agents = out[:, : 6 * N_AGENTS].reshape(B, N_AGENTS, 6)
        agents[..., 0] = (self._pos[..., 0] + 0.5) / n
        agents[..., 1] = (self._pos[..., 1] + 0.5) / n
        agents[..., 2:] = self._ori[..., None] == np.arange(4)
        boxes = out[:, 6 * N_AGENTS :].reshape(B, N_BOXES, 2)
        boxes[..., 0] = (self._box[..., 0] + 0.5) / n
        boxes[:, BIG_BOX, 0] = (self._box[:, BIG_BOX, 0] + 1.0) / n  # the big box by its centre
        boxes[..., 1] = (self._box[..., 1] + 0.5) / n
        return out.astype(dtype, copy=False)

    def render_frame(self, index: int = 0, mode: str = "ansi") -> str | np.ndarray:
        if not 0 <= index < self.num_envs:
            raise ValueError(f"{self.name}: env index {index} outside 0..{self.num_envs - 1}")
        snapshot = render.Snapshot(
            size=self.size,
            agent_cells=self._pos[index].copy(),
            agent_orientations=self._ori[index].copy(),
            box_cells=self._box[index].copy(),
            waypoints=None if self.micro else self.layout.waypoints,
        )
        if mode == "ansi":
            return render.ansi(snapshot)
        if mode == "rgb_array":
            return render.rgb(snapshot)
        raise ValueError(f"{self.name}: unknown render mode {mode!r}; use 'ansi' or 'rgb_array'")

    # ------------------------------------------------------------------ extras
    def snapshot(self, index: int = 0) -> dict[str, np.ndarray]:
        """Internal positions and flags of copy ``index`` (for debugging and tests)."""
        return {
            "agent_cells": self._pos[index].copy(),
            "agent_orientations": self._ori[index].copy(),
            "last_waypoint": self._last_wp[index].copy(),
            "pushing": self._pushing[index].copy(),
            "box_cells": self._box[index].copy(),
        }


def _finite_float(name: str, value: Any) -> float:
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"BoxPushing {name} must be a number, got {value!r}") from None
    if not np.isfinite(out):
        raise ValueError(f"BoxPushing {name} must be finite, got {value!r}")
    return out
