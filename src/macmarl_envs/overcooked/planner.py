"""The macro controller's path planner (spec 8.5): A* on an agent's belief grid, first move only.

Bit-exactness depends on the heap mechanics (Q13): nodes are ordered by the *non-strict*
relation "f smaller, or f equal and pass flag not larger", the frontier is an array heap
operated exactly like CPython's ``heapq`` with that relation as less-than, and cells are
marked visited when pushed. This is the env's hot spot, so it is compiled with numba
(``cache=True`` keeps later start-ups short).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from macmarl_envs.overcooked.layouts import AGENT, FLOOR

STAY = 4
# Expansion order of the reference planner: right, left, down, up (action indices 0, 2, 1, 3).
EXPAND_ACTIONS = np.array([0, 2, 1, 3], dtype=np.int64)
ACTION_DX = np.array([0, 1, 0, -1, 0], dtype=np.int64)
ACTION_DY = np.array([1, 0, -1, 0, 0], dtype=np.int64)


# Rows of the planner's int64 work array (indexed directly: row views would cost refcounts).
NODE_X, NODE_Y, NODE_G, NODE_ACT, NODE_KEY, HEAP = range(6)


@njit(cache=True, inline="always")
def _sift_toward_root(w, pos):
    item = w[HEAP, pos]
    key = w[NODE_KEY, item]
    while pos > 0:
        parent = (pos - 1) >> 1
        if key <= w[NODE_KEY, w[HEAP, parent]]:
            w[HEAP, pos] = w[HEAP, parent]
            pos = parent
            continue
        break
    w[HEAP, pos] = item


@njit(cache=True, inline="always")
def _pop(w, size):
    """heapq.heappop on the heap row's first ``size`` entries; returns (node, new size)."""
    size -= 1
    last = w[HEAP, size]
    if size == 0:
        return last, 0
    top = w[HEAP, 0]
    w[HEAP, 0] = last
    pos = 0
    child = 1
    while child < size:
        right = child + 1
        if right < size and not w[NODE_KEY, w[HEAP, child]] <= w[NODE_KEY, w[HEAP, right]]:
            child = right
        w[HEAP, pos] = w[HEAP, child]
        pos = child
        child = 2 * pos + 1
    w[HEAP, pos] = last
    _sift_toward_root(w, pos)
    return top, size


@njit(cache=True)
def first_move(
    bgrid: np.ndarray, n: int, sx: int, sy: int, tx: int, ty: int, scratch: np.ndarray, visited: np.ndarray
) -> int:
    """First primitive action of the planner's path from (sx, sy) to (tx, ty), or STAY.

    ``bgrid`` is the agent's flattened belief grid (cell (x, y) at ``x * n + y``; belief floor
    and belief agent cells are passable); ``scratch`` is an int64 work array of shape
    [6, n * n] and ``visited`` a bool [n * n] array (both overwritten).

    Node order: a precedes b iff f_a < f_b or (f_a == f_b and pass_a <= pass_b), which is
    exactly ``key_a <= key_b`` with ``key = 2 f + pass`` (pass is 0 or 1).
    """
    w = scratch
    for c in range(n * n):
        visited[c] = False
    w[NODE_X, 0], w[NODE_Y, 0], w[NODE_G, 0], w[NODE_ACT, 0] = sx, sy, 0, -1
    w[NODE_KEY, 0] = 2 * (abs(sx - tx) + abs(sy - ty))
    n_nodes = 1
    w[HEAP, 0] = 0
    size = 1
    visited[sx * n + sy] = True
    while size > 0:
        node, size = _pop(w, size)
        x, y = w[NODE_X, node], w[NODE_Y, node]
        g1 = w[NODE_G, node] + 1
        inherited = w[NODE_ACT, node]
        for k in range(4):
            a = EXPAND_ACTIONS[k]
            cx = x + ACTION_DX[a]
            cy = y + ACTION_DY[a]
            if cx < 0 or cy < 0 or cx >= n or cy >= n:
                continue
            c = cx * n + cy
            if visited[c]:
                continue
            first = inherited if inherited >= 0 else a
            code = bgrid[c]
            if code == FLOOR or code == AGENT:
                w[NODE_X, n_nodes], w[NODE_Y, n_nodes], w[NODE_G, n_nodes], w[NODE_ACT, n_nodes] = cx, cy, g1, first
                w[NODE_KEY, n_nodes] = 2 * (g1 + abs(cx - tx) + abs(cy - ty)) + (1 if code == AGENT else 0)
                w[HEAP, size] = n_nodes
                _sift_toward_root(w, size)
                size += 1
                n_nodes += 1
                visited[c] = True
            if cx == tx and cy == ty:
                return first
    return STAY
