"""Overcooked kitchens as ASCII maps: the families, the paper's fixed maps and the map parser.

A layout is a list of equal-length strings in the spec's legend (``#`` counter, ``.`` floor,
``T L O`` / ``A``..``F`` ingredients, ``P`` plate, ``K`` knife, ``$`` delivery, digits =
agent index; x = row, y = column). :func:`parse_layout` turns one into a :class:`Layout`
(content grid, static grid and every entity's start cell in observation order) and rejects
malformed maps with a ``ValueError`` that names the problem. Fixed maps, ``-Rand`` draws and
user maps all go through it.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Sequence

import numpy as np

# Content codes of the simulator's cell grid (one scheme for both families).
FLOOR, COUNTER, AGENT, PLATE, KNIFE, DELIVERY, INGREDIENT0 = 0, 1, 2, 3, 4, 5, 6

ITEM_CHARS = {"P": PLATE, "K": KNIFE, "$": DELIVERY}


@dataclass(frozen=True)
class Family:
    """The constants of one Overcooked code path (small 7x7 or large 11x11)."""

    name: str
    size: int
    ingredients: tuple[str, ...]  # map letters, in observation (entity) order
    ingredient_names: tuple[str, ...]
    n_plates: int
    n_knives: int
    n_agents: int
    large: bool
    column_scan: bool  # number plates/knives by column-by-column scan (small, Q12)

    @property
    def n_ingredients(self) -> int:
        return len(self.ingredients)

    @property
    def n_entities(self) -> int:
        return self.n_ingredients + self.n_plates + self.n_knives + 1 + self.n_agents

    @property
    def plate0(self) -> int:
        return self.n_ingredients

    @property
    def knife0(self) -> int:
        return self.plate0 + self.n_plates

    @property
    def delivery(self) -> int:
        return self.knife0 + self.n_knives

    @property
    def agent0(self) -> int:
        return self.delivery + 1

    @property
    def state_dim(self) -> int:
        return 3 * self.n_ingredients + 2 * (self.n_plates + self.n_knives + 1 + self.n_agents)

    @property
    def obs_dim(self) -> int:
        return self.state_dim + (0 if self.large else len(SMALL_TASKS))


SMALL = Family("small", 7, ("T", "L", "O"), ("tomato", "lettuce", "onion"), 2, 2, 3, False, True)
LARGE = Family("large", 11, tuple("ABCDEF"), tuple("ABCDEF"), 4, 4, 6, True, False)

# Small-family recipes (task index -> ingredient indices in T, L, O order); ACAC uses task 6.
SMALL_TASKS: tuple[tuple[int, ...], ...] = ((0,), (1,), (2,), (0, 1), (0, 2), (1, 2), (0, 1, 2))
SMALL_TASK_NAMES = (
    "tomato salad",
    "lettuce salad",
    "onion salad",
    "lettuce-tomato salad",
    "onion-tomato salad",
    "lettuce-onion salad",
    "lettuce-onion-tomato salad",
)

MAPS: dict[tuple[str, str], tuple[str, ...]] = {
    ("small", "A"): ("#####T#", "K.0.2.L", "K.....O", "$.....#", "#.....#", "#.1...P", "#####P#"),
    ("small", "B"): ("#####T#", "K.0#2.L", "K..#..O", "$..#..#", "#..#..#", "#.1#..P", "#####P#"),
    ("small", "C"): ("#####T#", "K.0#2.L", "K..#..O", "$..#..#", "#..#..#", "#.1...P", "#####P#"),
    ("large", "A"): (
        "#######FDB#",
        "K...0.1...A",
        "K...2.3...C",
        "K.........E",
        "K.........#",
        "$.........#",
        "#.........#",
        "#.........#",
        "#.........P",
        "#...4.5...P",
        "########PP#",
    ),
    ("large", "B"): (
        "#######FDB#",
        "K...0#1...A",
        "K...2#3...C",
        "K....#....E",
        "K....#....#",
        "$....#....#",
        "#....#....#",
        "#....#....#",
        "#....#....P",
        "#...4#5...P",
        "########PP#",
    ),
    ("large", "C"): (
        "#######FDB#",
        "K...0#1...A",
        "K...2#3...C",
        "K....#....E",
        "K....#....#",
        "$....#....#",
        "#....#....#",
        "#....#....#",
        "#....#....P",
        "#...4.5...P",
        "########PP#",
    ),
}

# "go to counter" candidate rows on the wall column N div 2 (maps B and C only).
COUNTER_ROWS: dict[tuple[str, str], tuple[int, ...]] = {
    ("small", "B"): (3, 2, 4, 1, 5),
    ("small", "C"): (3, 2, 4, 1),
    ("large", "B"): (5, 4, 6, 3, 7, 2, 8, 1, 9),
    ("large", "C"): (5, 4, 6, 3, 7, 2, 8, 1),
}


@dataclass(frozen=True)
class Layout:
    """A parsed kitchen: cell contents, walls, and each entity's start cell in entity order."""

    rows: tuple[str, ...]
    grid: np.ndarray  # [N, N] int8 content codes (FLOOR, COUNTER, AGENT, PLATE, ...)
    static: np.ndarray  # [N, N] int8: FLOOR or COUNTER (entities' cells are counter)
    positions: np.ndarray  # [E, 2] int64 start cell of every entity, in entity order


def family_chars(family: Family) -> set[str]:
    return {"#", "."} | set(ITEM_CHARS) | set(family.ingredients) | {str(i) for i in range(family.n_agents)}


def normalize_rows(rows: Sequence[str] | str) -> tuple[str, ...]:
    """Accept a list of row strings (or one multi-line string); single-space separated cells
    (as the spec prints maps) are collapsed."""
    if isinstance(rows, str):
        rows = [r for r in rows.splitlines() if r.strip()]
    try:
        rows = [str(r) for r in rows]
    except TypeError:
        raise ValueError(f"layout must be a list of strings, got {type(rows).__name__}") from None
    if not rows:
        raise ValueError("layout is empty")
    rows = [r.strip() for r in rows]
    if all(len(r) % 2 == 1 and all(c == " " for c in r[1::2]) for r in rows):
        rows = [r[::2] for r in rows]
    return tuple(rows)


def _scan(cells: list[tuple[int, int]], column: bool) -> list[tuple[int, int]]:
    return sorted(cells, key=(lambda c: (c[1], c[0])) if column else (lambda c: c))


def floor_regions(static: np.ndarray) -> np.ndarray:
    """Label of each floor cell's 4-connected region (-1 for counters)."""
    n_rows, n_cols = static.shape
    label = np.full(static.shape, -1, dtype=np.int64)
    current = 0
    for sx in range(n_rows):
        for sy in range(n_cols):
            if static[sx, sy] != FLOOR or label[sx, sy] >= 0:
                continue
            stack = [(sx, sy)]
            label[sx, sy] = current
            while stack:
                x, y = stack.pop()
                for dx, dy in ((0, 1), (1, 0), (0, -1), (-1, 0)):
                    nx, ny = x + dx, y + dy
                    if 0 <= nx < n_rows and 0 <= ny < n_cols and static[nx, ny] == FLOOR and label[nx, ny] < 0:
                        label[nx, ny] = current
                        stack.append((nx, ny))
            current += 1
    return label


def adjacent_regions(label: np.ndarray, cell: tuple[int, int]) -> set[int]:
    """Labels (from :func:`floor_regions`) of the floor regions next to ``cell``."""
    x, y = cell
    out = set()
    for dx, dy in ((0, 1), (1, 0), (0, -1), (-1, 0)):
        nx, ny = x + dx, y + dy
        if 0 <= nx < label.shape[0] and 0 <= ny < label.shape[1] and label[nx, ny] >= 0:
            out.add(int(label[nx, ny]))
    return out


def parse_layout(rows: Sequence[str] | str, family: Family) -> Layout:
    """Parse an ASCII kitchen for ``family``; raises ValueError naming what is wrong."""
    return _parse_cached(normalize_rows(rows), family)


@lru_cache(maxsize=4096)
def _parse_cached(rows: tuple[str, ...], family: Family) -> Layout:
    n = family.size
    widths = {len(r) for r in rows}
    if len(widths) != 1:
        raise ValueError(f"layout rows are ragged (row lengths {[len(r) for r in rows]}); every row needs {n} cells")
    if len(rows) != n or widths != {n}:
        raise ValueError(f"layout is {len(rows)}x{widths.pop()}, the {family.name} family needs {n}x{n}")
    allowed = family_chars(family)
    for x, row in enumerate(rows):
        for y, ch in enumerate(row):
            if ch not in allowed:
                raise ValueError(
                    f"unknown character {ch!r} at (x={x}, y={y}); the {family.name} family allows "
                    f"{''.join(sorted(allowed))}"
                )
    grid = np.full((n, n), COUNTER, dtype=np.int8)
    static = np.full((n, n), COUNTER, dtype=np.int8)
    ingredients: dict[str, list[tuple[int, int]]] = {c: [] for c in family.ingredients}
    plates, knives, deliveries = [], [], []
    agents: dict[int, list[tuple[int, int]]] = {i: [] for i in range(family.n_agents)}
    for x, row in enumerate(rows):
        for y, ch in enumerate(row):
            on_ring = x in (0, n - 1) or y in (0, n - 1)
            if ch == "." or ch.isdigit():
                if on_ring:
                    raise ValueError(
                        f"walkable cell {ch!r} at (x={x}, y={y}) on the outer ring; the ring must be counter"
                    )
                static[x, y] = FLOOR
                grid[x, y] = FLOOR if ch == "." else AGENT
                if ch.isdigit():
                    agents[int(ch)].append((x, y))
            elif ch == "P":
                grid[x, y] = PLATE
                plates.append((x, y))
            elif ch == "K":
                grid[x, y] = KNIFE
                knives.append((x, y))
            elif ch == "$":
                grid[x, y] = DELIVERY
                deliveries.append((x, y))
            elif ch in ingredients:
                grid[x, y] = INGREDIENT0 + family.ingredients.index(ch)
                ingredients[ch].append((x, y))
    for i, cells in agents.items():
        if len(cells) != 1:
            raise ValueError(
                f"wrong agent count: agent digit '{i}' appears {len(cells)} times; the {family.name} family "
                f"needs exactly one of each of 0..{family.n_agents - 1}"
            )
    for ch, cells in ingredients.items():
        if len(cells) != 1:
            raise ValueError(f"ingredient {ch!r} appears {len(cells)} times; it must appear exactly once")
    for what, cells, want in (("plate 'P'", plates, family.n_plates), ("knife 'K'", knives, family.n_knives),
                              ("delivery '$'", deliveries, 1)):
        if len(cells) != want:
            raise ValueError(f"{what} appears {len(cells)} times; the {family.name} family needs {want}")
    agent_cells = [agents[i][0] for i in range(family.n_agents)]
    positions = (
        [ingredients[c][0] for c in family.ingredients]
        + _scan(plates, family.column_scan)
        + _scan(knives, family.column_scan)
        + deliveries
        + agent_cells
    )
    labels = floor_regions(static)
    agent_regions = {int(labels[c]) for c in agent_cells}
    names = (
        [f"ingredient {c!r}" for c in family.ingredients]
        + [f"plate {k + 1}" for k in range(family.n_plates)]
        + [f"knife {k + 1}" for k in range(family.n_knives)]
        + ["delivery '$'"]
    )
    for name, cell in zip(names, positions):
        if not adjacent_regions(labels, cell) & agent_regions:
            raise ValueError(f"unreachable {name} at (x={cell[0]}, y={cell[1]}): no agent can stand next to it")
    grid.setflags(write=False)
    static.setflags(write=False)
    pos = np.asarray(positions, dtype=np.int64)
    pos.setflags(write=False)
    return Layout(rows=rows, grid=grid, static=static, positions=pos)


def layout_from_codes(
    grid: Sequence[Sequence[int]], agents: Sequence[Sequence[int]], family: Family
) -> tuple[str, ...]:
    """ASCII rows of a layout recorded as the reference's cell codes (golden files)."""
    if family.large:
        codes = {0: ".", 1: "#", 2: ".", 3: "P", 4: "K", 5: "$"} | {6 + k: c for k, c in enumerate(family.ingredients)}
    else:
        codes = {0: ".", 1: "#", 2: ".", 3: "T", 4: "L", 5: "P", 6: "K", 7: "$", 8: "O"}
    rows = [[codes[int(c)] for c in row] for row in grid]
    for i, (x, y) in enumerate(agents):
        rows[x][y] = str(i)
    return tuple("".join(r) for r in rows)
