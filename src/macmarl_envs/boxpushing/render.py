"""Pictures of one BoxPushing env copy: a text map (``ansi``) and an RGB image (numpy only).

Text map, one character per cell, north (the goal row) on top: ``.`` floor, ``w`` waypoint
(macro env), ``s`` small box, ``B`` big box, ``0``/``1`` the agent with that index (drawn over
boxes and waypoints), ``*`` both agents in one cell. Agents outside the grid (quirks Q2, Q14)
are not drawn.

RGB image: light floor with a green goal row, yellow waypoint squares, brown boxes (the big
box dark brown across its two cells), agent 0 blue and agent 1 red discs with a white dot on
the side they face.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from macmarl_envs.boxpushing.layout import BIG_BOX

CELL_PX = 24
_DC = (0, 1, 0, -1)
_DR = (1, 0, -1, 0)
_FLOOR = (236, 236, 236)
_GOAL = (196, 232, 196)
_GRID_LINE = (170, 170, 170)
_WAYPOINT = (250, 232, 150)
_SMALL_BOX = (186, 130, 72)
_BIG_BOX = (118, 78, 38)
_AGENTS = ((40, 90, 220), (220, 60, 50))
_FACING_DOT = (255, 255, 255)


@dataclass(frozen=True)
class Snapshot:
    """What a picture needs from one env copy (integer cells, the big box by its left cell)."""

    size: int
    agent_cells: np.ndarray  # [N, 2]
    agent_orientations: np.ndarray  # [N]
    box_cells: np.ndarray  # [3, 2]
    waypoints: np.ndarray | None  # [4, 2], None for the micro env


def _box_cells(snap: Snapshot) -> list[tuple[int, int, int]]:
    """(column, row, box index) of every cell a box covers."""
    cells = []
    for j, (c, r) in enumerate(snap.box_cells.tolist()):
        cells.append((c, r, j))
        if j == BIG_BOX:
            cells.append((c + 1, r, j))
    return cells


def _inside(c: int, r: int, n: int) -> bool:
    return 0 <= c < n and 0 <= r < n


def ansi(snap: Snapshot) -> str:
    """The text map, rows from the goal row (top) down to row 0."""
    n = snap.size
    grid = [["."] * n for _ in range(n)]
    if snap.waypoints is not None:
        for c, r in snap.waypoints.tolist():
            grid[r][c] = "w"
    for c, r, j in _box_cells(snap):
        if _inside(c, r, n):
            grid[r][c] = "B" if j == BIG_BOX else "s"
    for i, (c, r) in enumerate(snap.agent_cells.tolist()):
        if _inside(c, r, n):
            grid[r][c] = "*" if grid[r][c].isdigit() else str(i)
    return "\n".join("".join(row) for row in reversed(grid))


def _cell_origin(c: int, r: int, n: int) -> tuple[int, int]:
    """Pixel (y, x) of the top-left corner of cell (c, r)."""
    return (n - 1 - r) * CELL_PX, c * CELL_PX


def rgb(snap: Snapshot) -> np.ndarray:
    """The picture as a ``[size*24, size*24, 3]`` uint8 array."""
    n = snap.size
    img = np.empty((n * CELL_PX, n * CELL_PX, 3), dtype=np.uint8)
    img[:] = _FLOOR
    img[:CELL_PX] = _GOAL
    img[::CELL_PX, :] = _GRID_LINE
    img[:, ::CELL_PX] = _GRID_LINE
    inset = CELL_PX // 6
    if snap.waypoints is not None:
        for c, r in snap.waypoints.tolist():
            y, x = _cell_origin(c, r, n)
            img[y + inset : y + CELL_PX - inset, x + inset : x + CELL_PX - inset] = _WAYPOINT
    for j, (c, r) in enumerate(snap.box_cells.tolist()):
        width = 2 if j == BIG_BOX else 1
        y, x = _cell_origin(c, r, n)
        y0, y1 = max(y + 2, 0), min(y + CELL_PX - 1, img.shape[0])
        x0, x1 = max(x + 2, 0), min(x + width * CELL_PX - 1, img.shape[1])
        if _inside(c, r, n) and y0 < y1 and x0 < x1:
            img[y0:y1, x0:x1] = _BIG_BOX if j == BIG_BOX else _SMALL_BOX
    yy, xx = np.mgrid[0:CELL_PX, 0:CELL_PX] + 0.5
    cells = [tuple(cell) for cell in snap.agent_cells.tolist()]
    for i, ((c, r), o) in enumerate(zip(cells, snap.agent_orientations.tolist())):
        if not _inside(c, r, n):
            continue
        shared = cells.count((c, r)) > 1
        radius = CELL_PX * (0.22 if shared else 0.36)
        cy = CELL_PX / 2
        cx = CELL_PX / 2 + (CELL_PX * (0.25 if i else -0.25) if shared else 0.0)
        disc = (yy - cy) ** 2 + (xx - cx) ** 2 <= radius**2
        dy, dx = cy - _DR[o] * radius * 0.6, cx + _DC[o] * radius * 0.6
        dot = (yy - dy) ** 2 + (xx - dx) ** 2 <= (radius * 0.35) ** 2
        y, x = _cell_origin(c, r, n)
        patch = img[y : y + CELL_PX, x : x + CELL_PX]
        patch[disc] = _AGENTS[i % len(_AGENTS)]
        patch[dot & disc] = _FACING_DOT
    return img
