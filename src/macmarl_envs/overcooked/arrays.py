"""The batched Overcooked state and rule constants as named tuples of arrays (numba-friendly).

Every compiled rule takes a :class:`Kitchen` (the mutable state of ``B`` env copies, leading
axis = copy) and a :class:`Rules` (constants of one env configuration). Entity indices follow
the observation order: ingredients, plates, knives, delivery, agents.

Performance notes: only the top-level kernels (``kernel``) take the tuples; they unpack them
once and hand plain arrays and integers to the rules (a compiled function passing a tuple of
arrays on to other compiled functions measured 0.3-1 us per call site, several times the
rule's own cost). For the same reason (reference counts) the rules index arrays directly,
``a[b, i, k]``, instead of taking row views such as ``a[b]``. Small helpers are inlined.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np

from macmarl_envs.overcooked.layouts import SMALL_TASKS, Family

# Macro-action kinds (the rule a macro index runs) and their argument.
MK_STAY, MK_GET_INGREDIENT, MK_GET_PLATE, MK_GO_KNIFE, MK_DELIVER, MK_CHOP, MK_GO_COUNTER, MK_MOVE = range(8)

Kitchen = namedtuple(
    "Kitchen",
    [
        "grid",  # [B, N, N] int8 ground-truth cell contents
        "static",  # [B, N, N] int8 floor / counter
        "pos",  # [B, E, 2] int64 true entity positions
        "init",  # [B, E, 2] int64 positions at episode start
        "chop",  # [B, I] int64 chop progress 0..3
        "chopped",  # [B, I] bool
        "plate_items",  # [B, P, I] int64 multiplicity of each ingredient on each plate
        "holding",  # [B, n] int64 entity held by each agent, -1 none
        "knife_holds",  # [B, K] int64 entity on each knife, -1 none
        "macro",  # [B, n] int64 current macro-action
        "ready",  # [B, n] bool macro-action ended (next action is read)
        "chop_count",  # [B, n] int64 chop-macro counter (persists, Q10)
        "primitive",  # [B, n] int64 primitive action each agent executed in the last step (-1 at reset)
        "belief",  # [B, n, E, 2] int64 believed entity positions
        "belief_progress",  # [B, n, I] float64 believed chop progress (micro observation)
        "obs",  # [B, n, D] float32 held observation
    ],
)

Rules = namedtuple(
    "Rules",
    [
        "size",  # N
        "n_ingredients",
        "n_plates",
        "n_knives",
        "n_agents",
        "large",  # large-family code path (rotations, no deliver hacks, count recipe test)
        "micro",  # primitive-action env (no controller, belief observation)
        "macro_kind",  # [A] int64
        "macro_arg",  # [A] int64
        "counter_rows",  # [R] int64 candidate rows of "go to counter"
        "recipe",  # [I] bool ingredient belongs to the dish (finishing its chop earns the subtask reward)
        "one_hot",  # index of the recipe one-hot entry, -1 for none
        "coord",  # [N] float32 x / N (a table: exact, and cheaper than dividing)
        "chop_value",  # [4] float32 c / 3
        "rewards",  # [4] float64 step penalty, subtask finished, correct delivery, wrong delivery
    ],
)


def macro_table(family: Family, map_type: str) -> tuple[tuple[str, ...], np.ndarray, np.ndarray]:
    """Names, kinds and arguments of the macro-actions of one family and map (spec 8.1)."""
    entries: list[tuple[str, int, int]] = [("stay", MK_STAY, 0)]
    entries += [(f"get {name}", MK_GET_INGREDIENT, k) for k, name in enumerate(family.ingredient_names)]
    entries += [(f"get plate {k + 1}", MK_GET_PLATE, k) for k in range(family.n_plates)]
    entries += [(f"go to knife {k + 1}", MK_GO_KNIFE, k) for k in range(family.n_knives)]
    entries += [("deliver", MK_DELIVER, 0), ("chop", MK_CHOP, 0)]
    if map_type in ("B", "C"):
        entries.append(("go to counter", MK_GO_COUNTER, 0))
    entries += [(name, MK_MOVE, a) for a, name in enumerate(("right", "down", "left", "up"))]
    names = tuple(e[0] for e in entries)
    return names, np.array([e[1] for e in entries], dtype=np.int64), np.array([e[2] for e in entries], dtype=np.int64)


def make_rules(
    family: Family,
    map_type: str,
    micro: bool,
    counter_rows: tuple[int, ...],
    task: int,
    rewards: dict[str, float],
) -> Rules:
    """The constants of one configuration (see :class:`Rules`)."""
    _, kinds, args = macro_table(family, map_type)
    if family.large:
        recipe = np.ones(family.n_ingredients, dtype=bool)
        one_hot = -1
    else:
        if not 0 <= task < len(SMALL_TASKS):
            raise ValueError(f"task must be in 0..{len(SMALL_TASKS) - 1}, got {task!r}")
        recipe = np.zeros(family.n_ingredients, dtype=bool)
        recipe[list(SMALL_TASKS[task])] = True
        one_hot = family.state_dim + task
    return Rules(
        size=family.size,
        n_ingredients=family.n_ingredients,
        n_plates=family.n_plates,
        n_knives=family.n_knives,
        n_agents=family.n_agents,
        large=family.large,
        micro=bool(micro),
        macro_kind=kinds,
        macro_arg=args,
        counter_rows=np.array(counter_rows, dtype=np.int64).reshape(-1),
        recipe=recipe,
        one_hot=int(one_hot),
        coord=(np.arange(family.size, dtype=np.float64) / family.size).astype(np.float32),
        chop_value=(np.arange(4, dtype=np.float64) / 3).astype(np.float32),
        rewards=np.array(
            [rewards[k] for k in ("step penalty", "subtask finished", "correct delivery", "wrong delivery")],
            dtype=np.float64,
        ),
    )


def allocate_kitchen(family: Family, num_envs: int, obs_dim: int) -> Kitchen:
    """Zeroed state arrays for ``num_envs`` copies."""
    B, N, E, n = num_envs, family.size, family.n_entities, family.n_agents
    I, P, K = family.n_ingredients, family.n_plates, family.n_knives
    return Kitchen(
        grid=np.zeros((B, N, N), dtype=np.int8),
        static=np.zeros((B, N, N), dtype=np.int8),
        pos=np.zeros((B, E, 2), dtype=np.int64),
        init=np.zeros((B, E, 2), dtype=np.int64),
        chop=np.zeros((B, I), dtype=np.int64),
        chopped=np.zeros((B, I), dtype=bool),
        plate_items=np.zeros((B, P, I), dtype=np.int64),
        holding=np.full((B, n), -1, dtype=np.int64),
        knife_holds=np.full((B, K), -1, dtype=np.int64),
        macro=np.full((B, n), -1, dtype=np.int64),
        ready=np.ones((B, n), dtype=bool),
        chop_count=np.zeros((B, n), dtype=np.int64),
        primitive=np.full((B, n), -1, dtype=np.int64),
        belief=np.zeros((B, n, E, 2), dtype=np.int64),
        belief_progress=np.zeros((B, n, I), dtype=np.float64),
        obs=np.zeros((B, n, obs_dim), dtype=np.float32),
    )
