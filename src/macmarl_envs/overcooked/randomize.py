"""The -Rand layout generator (spec section 12), drawing from the env copy's own generator.

The draw follows the reference's procedure (agents first, as a set, with both halves of map B
occupied; then every other object, in ascending reference cell code, on a free outer-ring
cell that touches walkable floor) and returns ASCII rows, which then go through the same
parser as every other map. The reference draws from NumPy's global legacy generator; here
the per-copy ``numpy.random.Generator`` is used by default, so layouts are distributionally
equal to the reference's, not identical for the same seed (golden replays inject the recorded
layout). :class:`LegacyDraws` (a private legacy ``RandomState`` per copy) reproduces the
reference's layouts exactly: with seed s the first layout is the reference's after a global
``np.random.seed(s)`` (spec 12, 15; test vector A5).
"""

from __future__ import annotations

import numpy as np

from macmarl_envs.overcooked.layouts import MAPS, Family

# Objects in ascending reference content code: small tomato 3, lettuce 4, plate 5, knife 6,
# delivery 7, onion 8; large plate 3, knife 4, delivery 5, A..F 6..11.
_SMALL_ORDER = ("T", "L", "P", "P", "K", "K", "$", "O")
_LARGE_ORDER = ("P",) * 4 + ("K",) * 4 + ("$",) + tuple("ABCDEF")


class LegacyDraws:
    """A private legacy Mersenne-Twister generator with the ``Generator.integers`` call shape."""

    def __init__(self, seed: int | None):
        self._state = np.random.RandomState(seed)

    def integers(self, low: int, high: int, size: int | None = None):
        return self._state.randint(low, high, size=size)

    def get_state(self) -> tuple:
        """The generator's state (a tuple of plain values and one array)."""
        return self._state.get_state()

    def set_state(self, state: tuple) -> None:
        self._state.set_state(tuple(state))


def ring_candidates(size: int, map_type: str) -> list[tuple[int, int]]:
    """Outer-ring cells an object may be placed on, sorted by (x, y)."""
    mid = size // 2
    cells = []
    for x in range(size):
        for y in range(size):
            on_ring = x in (0, size - 1) or y in (0, size - 1)
            corner = x in (0, size - 1) and y in (0, size - 1)
            if not on_ring or corner:
                continue
            if map_type == "B" and y == mid and x in (0, size - 1):
                continue
            if map_type == "C" and (x, y) == (0, mid):
                continue
            cells.append((x, y))
    return cells


def random_layout(family: Family, map_type: str, rng: np.random.Generator | LegacyDraws) -> tuple[str, ...]:
    """A randomized kitchen of ``map_type`` as ASCII rows; ``rng`` needs only ``integers``.

    The call sequence is the reference's: one size-2 draw in [1, N-1) per agent candidate,
    one scalar draw in [0, len(candidates)) per object placement attempt."""
    base = MAPS[(family.name, map_type)]
    size = family.size
    mid = size // 2
    work = [["." if ch == "." or ch.isdigit() else "#" for ch in row] for row in base]
    while True:
        agents: list[tuple[int, int]] = []
        for _ in range(family.n_agents):
            while True:
                x, y = (int(v) for v in rng.integers(1, size - 1, size=2))
                if work[x][y] == "." and (x, y) not in agents:
                    break
            agents.append((x, y))
        if map_type != "B" or (any(y < mid for _, y in agents) and any(y >= mid for _, y in agents)):
            break
    order = sorted(agents, key=(lambda c: (c[1], c[0])) if family.column_scan else (lambda c: c))
    for index, (x, y) in enumerate(order):
        work[x][y] = str(index)
    candidates = ring_candidates(size, map_type)
    for ch in _LARGE_ORDER if family.large else _SMALL_ORDER:
        while True:
            x, y = candidates[int(rng.integers(0, len(candidates)))]
            if work[x][y] == "#":
                work[x][y] = ch
                break
    return tuple("".join(row) for row in work)
