"""The batched Overcooked core: ``B`` kitchens stepped together by the compiled kernel."""

from __future__ import annotations

from typing import Any, Mapping, Sequence

import numpy as np

from macmarl_envs.core import VecEnvCore
from macmarl_envs.overcooked.arrays import Rules, allocate_kitchen, macro_table, make_rules
from macmarl_envs.overcooked.kernel import global_state, start_copies, step_copies
from macmarl_envs.overcooked.layouts import COUNTER_ROWS, LARGE, MAPS, SMALL, Family, Layout, parse_layout
from macmarl_envs.overcooked.randomize import LegacyDraws, random_layout
from macmarl_envs.overcooked import render

DEFAULT_REWARDS = {"subtask finished": 10.0, "correct delivery": 200.0, "wrong delivery": -5.0, "step penalty": -0.1}
FAMILIES = {"small": SMALL, "large": LARGE}
MICRO_ACTIONS = ("right", "down", "left", "up", "stay")


def env_name(family: str, map_type: str, rand: bool, micro: bool) -> str:
    """The paper's name of a configuration, e.g. ``ovcBR7``, ``ovcA11_N6``, ``ovcC7_micro``."""
    base = f"ovc{map_type}{'R' if rand else ''}"
    name = base + ("7" if family == "small" else "11_N6")
    return name + ("_micro" if micro else "")


class OvercookedCore(VecEnvCore):
    """Overcooked (ACAC): ``num_envs`` copies of one configuration as arrays.

    ``family`` ``"small"`` (7x7, 3 agents) or ``"large"`` (11x11, 6 agents); ``map_type``
    ``"A"``/``"B"``/``"C"``; ``rand`` draws a new layout at every episode start from the copy's
    generator; ``micro`` gives primitive actions (small family only). ``layout`` (ASCII rows)
    replaces the default map for every episode; ``reset(options={"layout": rows})`` for one
    episode. ``task`` picks the small-family recipe (6 = lettuce-onion-tomato salad);
    ``rewards`` overrides entries of :data:`DEFAULT_REWARDS`; ``unchopped_start=True`` makes the
    Large maps' ingredients start genuinely unchopped (no quirk Q1), as the paper's Large runs did. ``legacy_rand=True``
    draws -Rand layouts from a private legacy ``RandomState(seed + b)`` per copy instead of the
    copy's generator, which reproduces the reference's layouts exactly (spec 12).
    """

    def __init__(
        self,
        num_envs: int = 1,
        max_cycles: int | None = None,
        autoreset: bool = True,
        family: str = "small",
        map_type: str = "A",
        rand: bool = False,
        micro: bool = False,
        layout: Sequence[str] | str | None = None,
        task: int = 6,
        rewards: Mapping[str, float] | None = None,
        unchopped_start: bool = False,
        legacy_rand: bool = False,
    ):
        if family not in FAMILIES:
            raise ValueError(f"family must be one of {sorted(FAMILIES)}, got {family!r}")
        if map_type not in ("A", "B", "C"):
            raise ValueError(f"map_type must be 'A', 'B' or 'C', got {map_type!r}")
        fam: Family = FAMILIES[family]
        if micro and fam.large:
            raise ValueError("the micro-action version exists for the small (7x7) family only")
        unknown = set(rewards or {}) - set(DEFAULT_REWARDS)
        if unknown:
            raise ValueError(f"unknown reward entries {sorted(unknown)}; known: {sorted(DEFAULT_REWARDS)}")
        self.family = fam
        self.map_type = map_type
        self.rand = bool(rand)
        self.micro = bool(micro)
        self.task = int(task)
        self.legacy_rand = bool(legacy_rand)
        self._legacy: list[LegacyDraws] = []
        self.start_chopped = fam.large and not unchopped_start
        self.name = env_name(family, map_type, rand, micro)
        self.n_agents = fam.n_agents
        self.obs_dim = fam.obs_dim
        self.state_dim = fam.state_dim
        self.is_macro = not micro
        macro_names, _, _ = macro_table(fam, map_type)
        self.action_names = MICRO_ACTIONS if micro else macro_names
        self.n_actions = len(self.action_names)
        self.rules: Rules = make_rules(
            fam, map_type, micro, COUNTER_ROWS.get((family, map_type), ()), self.task,
            {**DEFAULT_REWARDS, **(rewards or {})},
        )
        self.default_layout: Layout | None = parse_layout(layout, fam) if layout is not None else None
        if max_cycles is None:
            max_cycles = 400 if fam.large else 200
        super().__init__(num_envs=num_envs, max_cycles=max_cycles, autoreset=autoreset)
        self.kitchen = allocate_kitchen(fam, self.num_envs, self.obs_dim)._replace(
            obs=self._obs, ready=self._ready, macro=self._cur_macro
        )
        self._reward = np.zeros(self.num_envs, dtype=np.float64)
        self._terminated = np.zeros(self.num_envs, dtype=bool)
        self._fixed = parse_layout(MAPS[(family, map_type)], fam)
        self._layouts: list[Layout] = [self._fixed] * self.num_envs

    # ------------------------------------------------------------------ layouts
    def episode_layout(self, index: int, rows: Sequence[str] | str | None = None) -> Layout:
        """The layout the next episode of copy ``index`` starts from."""
        if rows is not None:
            return parse_layout(rows, self.family)
        if self.default_layout is not None:
            return self.default_layout
        if self.rand:
            source = self._legacy[index] if self.legacy_rand else self.rng(index)
            return parse_layout(random_layout(self.family, self.map_type, source), self.family)
        return self._fixed

    def layout_rows(self, index: int = 0) -> tuple[str, ...]:
        """ASCII rows of the layout copy ``index``'s current episode started from."""
        return self._layouts[index].rows

    # ------------------------------------------------------------------ running state (checkpoints)
    def get_state(self) -> dict[str, Any]:
        """The base state (kitchen arrays included), each copy's current layout rows and the
        legacy draws' generator states."""
        state = super().get_state()
        state["layouts"] = [list(lay.rows) for lay in self._layouts]
        state["legacy"] = [draws.get_state() for draws in self._legacy]
        return state

    def set_state(self, state: dict[str, Any]) -> None:
        super().set_state(state)
        self._layouts = [parse_layout(rows, self.family) for rows in state["layouts"]]
        self._legacy = []
        for saved in state["legacy"]:
            self._legacy.append(LegacyDraws(None))
            self._legacy[-1].set_state(saved)

    # ------------------------------------------------------------------ VecEnvCore hooks
    def reset(self, seed: int | Sequence[int] | None = None, options: dict[str, Any] | None = None):
        if self.legacy_rand and (seed is not None or not self._legacy):
            seeds = self._expand_seed(seed) if seed is not None else [None] * self.num_envs
            self._legacy = [LegacyDraws(s) for s in seeds]
        return super().reset(seed=seed, options=options)

    def _reset_envs(self, idx: np.ndarray, options: dict[str, Any] | None) -> None:
        # Other option keys are ignored, as PettingZoo's API test expects.
        rows = options.get("layout") if options else None
        S = self.kitchen
        for b in idx:
            lay = self.episode_layout(int(b), rows)
            self._layouts[b] = lay
            S.grid[b] = lay.grid
            S.static[b] = lay.static
            S.init[b] = lay.positions
        start_copies(S, self.rules, np.asarray(idx, dtype=np.int64), self.start_chopped)

    def _step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        step_copies(self.kitchen, self.rules, actions, self._reward, self._terminated)
        return self._reward.copy(), self._terminated.copy()

    def state(self) -> np.ndarray:
        out = np.zeros((self.num_envs, self.state_dim), dtype=np.float32)
        global_state(self.kitchen, self.rules, out)
        return out

    def render_frame(self, index: int = 0, mode: str = "ansi") -> str | np.ndarray:
        S = self.kitchen
        snapshot = render.Snapshot(
            family=self.family, static=S.static[index].copy(), pos=S.pos[index].copy(),
            holding=S.holding[index].copy(), plate_items=S.plate_items[index].copy(),
            chop=S.chop[index].copy(), chopped=S.chopped[index].copy(),
        )
        if mode == "ansi":
            return render.ansi(snapshot)
        if mode == "rgb_array":
            return render.rgb_array(snapshot)
        raise ValueError(f"{self.name}: unknown render mode {mode!r}; use 'ansi' or 'rgb_array'")
