"""Initial BoxPushing layouts (spec section 3): where agents, boxes and waypoints start.

Positions are integer cells ``(column, row)`` with row 0 at the south edge; the big box is
stored by its left cell. The layout is the same at every reset.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

NORTH, EAST, SOUTH, WEST = 0, 1, 2, 3
SMALL_BOX_0, SMALL_BOX_1, BIG_BOX = 0, 1, 2
N_AGENTS = 2
N_BOXES = 3


@dataclass(frozen=True)
class Layout:
    """Start cells of one grid size (constants: never write to these arrays).

    The arrays stay writeable on purpose: numba types read-only arrays differently, and a
    pickled copy comes back writeable, which would compile every kernel twice.
    """

    size: int
    agent_cells: np.ndarray  # [2, 2] (column, row)
    agent_orientations: np.ndarray  # [2]
    box_cells: np.ndarray  # [3, 2] (column, row); the big box by its left cell
    waypoints: np.ndarray  # [4, 2] w0 below s0, w1 below s1, w2/w3 below B's left/right cell


def check_size(size: int) -> int:
    """The grid size as an int; odd sizes and sizes below 4 are rejected (quirk Q16)."""
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)):
        raise ValueError(f"BoxPushing size must be an even int >= 4, got {size!r}")
    size = int(size)
    if size < 4 or size % 2:
        raise ValueError(f"BoxPushing size must be an even int >= 4 (square grid), got {size}")
    return size


def make_layout(size: int) -> Layout:
    """The spec's layout for an even ``size`` >= 4 (hand-made for 4 and 6, formula from 8 on)."""
    n = check_size(size)
    k = n // 2
    if n >= 8:
        agents = [(1, 1), (n - 2, 1)]
        small_cols, big_left = (1, n - 2), k - 1
    elif n == 6:
        agents = [(0, 1), (5, 1)]
        small_cols, big_left = (0, 5), 2
    else:
        agents = [(0, 0), (3, 0)]
        small_cols, big_left = (0, 3), 1
    boxes = [(small_cols[0], k), (small_cols[1], k), (big_left, k)]
    waypoints = [(small_cols[0], k - 1), (small_cols[1], k - 1), (big_left, k - 1), (big_left + 1, k - 1)]
    return Layout(
        n,
        np.array(agents, dtype=np.int64),
        np.array([EAST, WEST], dtype=np.int64),
        np.array(boxes, dtype=np.int64),
        np.array(waypoints, dtype=np.int64),
    )
