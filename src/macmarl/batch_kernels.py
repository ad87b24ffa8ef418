"""Numba kernels behind :func:`macmarl.buffer.build_batch`: the decision-point squeeze of many episodes.

The episodes arrive concatenated: ``ready [R, N]`` / ``obs [R, N, D]`` / ``mask [R, N, A]``
with rows ``row0[e] .. row0[e + 1] - 1`` for episode ``e`` (its ``T_e + 1`` states), and
``actions [S, N]`` / ``reward [S]`` with rows ``step0[e] .. step0[e + 1] - 1`` (its ``T_e``
micro-steps). :func:`layout` sizes the batch, :func:`fill` writes it; the semantics are
those of the module docstring of :mod:`macmarl.buffer`. A discounted sum is accumulated
left to right with ``gamma ** d`` from ``pow``, in a fixed order, so a batch is the same bit for
bit whatever the number of episodes (tests/test_batch_kernels.py checks it against a plain-Python
statement of the squeeze).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def layout(ready: np.ndarray, row0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(points [E], own [N, E])``: decision points per episode (``l_0`` always counts) and
    completed macro-actions per agent (own start flags minus one, at least 0)."""
    E, N = row0.size - 1, ready.shape[1]
    points = np.zeros(E, np.int64)
    own = np.zeros((N, E), np.int64)
    for e in range(E):
        for r in range(row0[e], row0[e + 1]):
            hit = r == row0[e]
            for i in range(N):
                if ready[r, i]:
                    hit = True
                    own[i, e] += 1
            if hit:
                points[e] += 1
        for i in range(N):
            own[i, e] = max(own[i, e] - 1, 0)
    return points, own


@njit(cache=True)
def _discounted(reward: np.ndarray, start: int, stop: int, gamma: float) -> float:
    acc = 0.0
    for u in range(start, stop):
        acc += reward[u] * (gamma ** float(u - start))
    return acc


@njit(cache=True)
def fill(ready, obs, actions, reward, mask, terminated_in, row0, step0, keep, gamma,
         point_obs, point_start, point_time, point_valid, seg_reward, seg_len, seg_start, terminated,
         a_obs, a_act, a_time, a_seg, a_end_seg, a_end, a_rew, a_len, a_valid, a_mask) -> bool:
    """Write the batch of the episodes ``keep`` (indices into the concatenation) into the
    zero-initialised outputs; ``mask`` has ``A = 0`` columns when there are no action masks.
    Returns False when a ready agent's recorded action is negative (inconsistent input)."""
    N = ready.shape[1]
    has_mask = a_mask.shape[-1] > 0
    ok = True
    pts = np.empty(ready.shape[0], np.int64)
    starts = np.empty(ready.shape[0], np.int64)
    for b in range(keep.size):
        e = keep[b]
        r0, s0 = row0[e], step0[e]
        T = row0[e + 1] - r0 - 1
        n_p = 0
        for t in range(T + 1):
            hit = t == 0
            for i in range(N):
                if ready[r0 + t, i]:
                    hit = True
            if hit:
                pts[n_p] = t
                n_p += 1
        for j in range(n_p):
            t = pts[j]
            point_obs[b, j] = obs[r0 + t]
            for i in range(N):
                point_start[b, j, i] = ready[r0 + t, i] or j == 0
            point_time[b, j] = t + 1
            point_valid[b, j] = True
        for k in range(n_p - 1):
            seg_reward[b, k] = _discounted(reward, s0 + pts[k], s0 + pts[k + 1], gamma)
            seg_len[b, k] = pts[k + 1] - pts[k]
            seg_start[b, k] = pts[k]
        # Termination inside a trailing partial segment is treated as non-terminal (spec 4.1).
        terminated[b] = terminated_in[e] and pts[n_p - 1] == T
        for i in range(N):
            n_own = 0
            for t in range(T + 1):
                if ready[r0 + t, i]:
                    starts[n_own] = t
                    n_own += 1
            seg = 0
            for m in range(n_own - 1):  # the last flag is the end marker or an unfinished start
                s, end = starts[m], starts[m + 1] - 1
                while pts[seg] < s:
                    seg += 1
                end_seg = seg
                while end_seg + 1 < n_p and pts[end_seg + 1] <= end:
                    end_seg += 1
                a_obs[i, b, m] = obs[r0 + s, i]
                a_act[i, b, m] = actions[s0 + s, i]
                if actions[s0 + s, i] < 0:
                    ok = False
                a_time[i, b, m] = s + 1
                a_seg[i, b, m] = seg
                a_end_seg[i, b, m] = end_seg
                a_end[i, b, m] = end
                a_rew[i, b, m] = _discounted(reward, s0 + s, s0 + end + 1, gamma)
                a_len[i, b, m] = end - s + 1
                a_valid[i, b, m] = True
                if has_mask:
                    for a in range(a_mask.shape[-1]):
                        a_mask[i, b, m, a] = mask[r0 + s, i, a] > 0
    return ok
