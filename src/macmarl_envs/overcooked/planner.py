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


@njit(cache=True)
def _sift_toward_root(heap, key, pos):
    item = heap[pos]
    while pos > 0:
        parent = (pos - 1) >> 1
        if key[item] <= key[heap[parent]]:
            heap[pos] = heap[parent]
            pos = parent
            continue
        break
    heap[pos] = item


@njit(cache=True)
def _pop(heap, size, key):
    """heapq.heappop on ``heap[:size]``; returns (node, new size)."""
    size -= 1
    last = heap[size]
    if size == 0:
        return last, 0
    top = heap[0]
    heap[0] = last
    pos = 0
    child = 1
    while child < size:
        right = child + 1
        if right < size and not key[heap[child]] <= key[heap[right]]:
            child = right
        heap[pos] = heap[child]
        pos = child
        child = 2 * pos + 1
    heap[pos] = last
    _sift_toward_root(heap, key, pos)
    return top, size


@njit(cache=True)
def first_move(bgrid: np.ndarray, n: int, sx: int, sy: int, tx: int, ty: int, scratch: np.ndarray, visited: np.ndarray) -> int:
    """First primitive action of the planner's path from (sx, sy) to (tx, ty), or STAY.

    ``bgrid`` is the agent's flattened belief grid (cell (x, y) at ``x * n + y``; belief floor
    and belief agent cells are passable); ``scratch`` is an int64 work array of shape
    [6, n * n] and ``visited`` a bool [n * n] array (both overwritten).

    Node order: a precedes b iff f_a < f_b or (f_a == f_b and pass_a <= pass_b), which is
    exactly ``key_a <= key_b`` with ``key = 2 f + pass`` (pass is 0 or 1).
    """
    for c in range(n * n):
        visited[c] = False
    node_x = scratch[0]
    node_y = scratch[1]
    node_g = scratch[2]
    key = scratch[3]
    heap = scratch[4]
    act = scratch[5]
    node_x[0], node_y[0], node_g[0], act[0] = sx, sy, 0, -1
    key[0] = 2 * (abs(sx - tx) + abs(sy - ty))
    n_nodes = 1
    heap[0] = 0
    size = 1
    visited[sx * n + sy] = True
    while size > 0:
        node, size = _pop(heap, size, key)
        x, y = node_x[node], node_y[node]
        g1 = node_g[node] + 1
        for k in range(4):
            a = EXPAND_ACTIONS[k]
            cx = x + ACTION_DX[a]
            cy = y + ACTION_DY[a]
            if cx < 0 or cy < 0 or cx >= n or cy >= n:
                continue
            c = cx * n + cy
            if visited[c]:
                continue
            first = act[node] if act[node] >= 0 else a
            code = bgrid[c]
            if code == FLOOR or code == AGENT:
                node_x[n_nodes], node_y[n_nodes], node_g[n_nodes], act[n_nodes] = cx, cy, g1, first
                key[n_nodes] = 2 * (g1 + abs(cx - tx) + abs(cy - ty)) + (1 if code == AGENT else 0)
                heap[size] = n_nodes
                _sift_toward_root(heap, key, size)
                size += 1
                n_nodes += 1
                visited[c] = True
            if cx == tx and cy == ty:
                return first
    return STAY
