"""The BoxPushing rules (spec sections 4, 5.1 and 7) as compiled kernels over B env copies.

Each kernel loops over the batch axis and applies one micro-step to every copy in place.
The arrays are the core's (see :mod:`macmarl_envs.boxpushing.core`):

* ``pos`` [B, 2, 2] int64 agent cells (column, row), ``ori`` [B, 2] int64 orientation,
* ``last_wp`` [B, 2] int64 last waypoint reached (-1 none), ``pushing`` [B, 2] bool
  per-agent big-box flags, ``big_pushing`` [B] bool global big-box flag,
* ``box`` [B, 3, 2] int64 box cells (the big box by its left cell),
* ``done`` [B, 2] bool macro-action-ended flags (the ready flags), ``cur_macro`` [B, 2],
* ``obs`` [B, 2, 5] float32 held observations.

Rewards are accumulated in float64 in the spec's exact order, so they match the reference
bit for bit. The loops are per copy (the rules are sequential inside one step: agent 1 sees
the boxes agent 0 just moved); numba compiles them once and caches the machine code.
"""

from __future__ import annotations

import numba
import numpy as np

# Orientation 0..3 = N, E, S, W; north is increasing row.
_DC = np.array([0, 1, 0, -1], dtype=np.int64)
_DR = np.array([1, 0, -1, 0], dtype=np.int64)
_BIG = 2
_PUSH = 4
_TURN_COST = np.array([0, 1, 2, 1], dtype=np.int64)
_UNREACHABLE = np.int64(1) << 40  # f value of a blocked neighbour in the waypoint planner

_jit = numba.njit(cache=True, nogil=True)


@_jit
def _box_covers(box, b, j, c, r):
    if box[b, j, 1] != r:
        return False
    left = box[b, j, 0]
    if j == _BIG:
        return c == left or c == left + 1
    return c == left


@_jit
def _outside(c, r, size):
    return c < 0 or c >= size or r < 0 or r >= size


@_jit
def _at_edge(c, r, d, size):
    # Exact equality, as the reference: an agent outside the grid never satisfies it (Q2).
    if d == 0:
        return r == size - 1
    if d == 1:
        return c == size - 1
    if d == 2:
        return r == 0
    return c == 0


@_jit
def _turn_cost(k, o):
    # 0 facing k, 1 (a tenth) for a quarter turn, 2 for the opposite direction.
    return _TURN_COST[(k - o) & 3]


@_jit
def observe(pos, ori, box, obs, b, i, size):
    """Write agent ``i``'s 5-bit view of the cell ahead (spec 5.1) into ``obs[b, i]``."""
    o = ori[b, i]
    c = pos[b, i, 0] + _DC[o]
    r = pos[b, i, 1] + _DR[o]
    small = _box_covers(box, b, 0, c, r) or _box_covers(box, b, 1, c, r)
    big = _box_covers(box, b, _BIG, c, r)
    wall = _outside(c, r, size)
    mate = False
    for k in range(pos.shape[1]):
        if k != i and pos[b, k, 0] == c and pos[b, k, 1] == r:
            mate = True
    obs[b, i, 0] = 1.0 if small else 0.0
    obs[b, i, 1] = 1.0 if big else 0.0
    obs[b, i, 2] = 0.0 if (small or big or wall or mate) else 1.0
    obs[b, i, 3] = 1.0 if wall else 0.0
    obs[b, i, 4] = 1.0 if mate else 0.0


@_jit
def observe_envs(env_ids, pos, ori, box, obs, size):
    """Recompute every agent's observation in the env copies ``env_ids``."""
    for n in range(env_ids.shape[0]):
        b = env_ids[n]
        for i in range(pos.shape[1]):
            observe(pos, ori, box, obs, b, i, size)


@_jit
def reset_envs(
    env_ids, pos, ori, last_wp, pushing, big_pushing, box, obs, start_cells, start_ori, start_boxes, size,
):
    """Put the env copies ``env_ids`` back at the start layout and compute their observations."""
    for n in range(env_ids.shape[0]):
        b = env_ids[n]
        for i in range(pos.shape[1]):
            pos[b, i, 0] = start_cells[i, 0]
            pos[b, i, 1] = start_cells[i, 1]
            ori[b, i] = start_ori[i]
            last_wp[b, i] = -1
            pushing[b, i] = False
        for j in range(box.shape[1]):
            box[b, j, 0] = start_boxes[j, 0]
            box[b, j, 1] = start_boxes[j, 1]
        big_pushing[b] = False
        for i in range(pos.shape[1]):
            observe(pos, ori, box, obs, b, i, size)


@_jit
def _planner_blocked(box, b, c, r, true_occupancy):
    if true_occupancy:
        for j in range(3):
            if _box_covers(box, b, j, c, r):
                return True
        return False
    # Reference (Q1): only s0's current row is an obstacle row, at every box column.
    # Bitwise operators on purpose: no short-circuit branches in this hot loop.
    big = box[b, _BIG, 0]
    box_column = (c == box[b, 0, 0]) | (c == box[b, 1, 0]) | (c == big) | (c == big + 1)
    return (r == box[b, 0, 1]) & box_column


@_jit
def _goto_step(pos, ori, last_wp, done, box, waypoints, b, i, w, true_occupancy):
    """One micro-step of move-to-waypoint ``w`` (spec 4.4)."""
    wc = waypoints[w, 0]
    wr = waypoints[w, 1]
    c = pos[b, i, 0]
    r = pos[b, i, 1]
    o = ori[b, i]
    if c == wc and r == wr:
        ori[b, i] = 0
        last_wp[b, i] = w
        done[b, i] = True
        return
    best_k = 0
    best_f = _UNREACHABLE
    for k in range(4):
        nc = c + _DC[k]
        nr = r + _DR[k]
        # h in cells and t in tenths never tie across different h, so 10h + t orders exactly.
        f = 10 * (abs(nc - wc) + abs(nr - wr)) + _turn_cost(k, o)
        if _planner_blocked(box, b, nc, nr, true_occupancy):
            f = _UNREACHABLE
        if f < best_f:
            best_f = f
            best_k = k
    t = _turn_cost(best_k, o)
    if t == 0:
        c += _DC[best_k]
        r += _DR[best_k]
        pos[b, i, 0] = c
        pos[b, i, 1] = r
    elif t == 2:
        ori[b, i] = (o + 1) & 3
    else:
        ori[b, i] = best_k
    if c == wc and r == wr and ori[b, i] == 0:
        last_wp[b, i] = w
        done[b, i] = True


@_jit
def _walk_forward(pos, box, b, i, d, penalty, macro, size, done):
    """Step one cell ahead, pushing small boxes north; returns (penalty sum, pushed).

    ``macro`` selects the macro Push rules (edge bump before moving, done flags) over the
    micro Move_Forward rules (move, then step back from outside the grid).
    """
    pen = 0.0
    c0 = pos[b, i, 0]
    r0 = pos[b, i, 1]
    if macro and _at_edge(c0, r0, d, size):
        done[b, i] = True
        return pen + penalty, False
    c = c0 + _DC[d]
    r = r0 + _DR[d]
    if not macro and _outside(c, r, size):
        c = c0
        r = r0
        pen += penalty
    pushed = False
    for j in range(3):
        if _box_covers(box, b, j, c, r):
            if d == 0 and j != _BIG:
                box[b, j, 1] += 1
                pushed = True
                if macro and box[b, j, 1] == size - 1:
                    done[b, i] = True
            else:
                # Bump: back to the start cell; later boxes are checked against it.
                c = c0
                r = r0
                pen += penalty
                if macro:
                    done[b, i] = True
    pos[b, i, 0] = c
    pos[b, i, 1] = r
    return pen, pushed


@_jit
def _deliver(box, b, size, small_reward, big_reward):
    bonus = 0.0
    terminated = False
    for j in range(3):
        if box[b, j, 1] == size - 1:
            terminated = True
            bonus += big_reward if j == _BIG else small_reward
    return bonus, terminated


@_jit
def macro_step(
    actions, pos, ori, last_wp, pushing, big_pushing, box, done, cur_macro, obs, waypoints,
    size, small_reward, big_reward, penalty, step_reward, true_occupancy, joint_push_on_spots,
    reward_out, term_out,
):
    """One macro-env micro-step for every env copy (spec 4.3)."""
    n_agents = pos.shape[1]
    for b in range(actions.shape[0]):
        reward = step_reward
        # Joint-push trigger, before anyone moves: labels and orientation, not positions (Q3).
        if (
            actions[b, 0] == _PUSH and actions[b, 1] == _PUSH and done[b, 0] and done[b, 1]
            and ori[b, 0] == 0 and ori[b, 1] == 0
            and ((last_wp[b, 0] == 2 and last_wp[b, 1] == 3) or (last_wp[b, 0] == 3 and last_wp[b, 1] == 2))
        ):
            on_spots = True
            if joint_push_on_spots:
                for i in range(n_agents):
                    w = last_wp[b, i]
                    if pos[b, i, 0] != waypoints[w, 0] or pos[b, i, 1] != waypoints[w, 1]:
                        on_spots = False
            if on_spots:
                pushing[b, 0] = True
                pushing[b, 1] = True
                big_pushing[b] = True
        for i in range(n_agents):
            if pushing[b, i]:
                cur_macro[b, i] = _PUSH
                done[b, i] = False
                pos[b, i, 1] += 1
                continue
            if done[b, i]:
                cur_macro[b, i] = actions[b, i]
            done[b, i] = False
            m = cur_macro[b, i]
            pen = 0.0
            if m < _PUSH:
                _goto_step(pos, ori, last_wp, done, box, waypoints, b, i, m, true_occupancy)
            elif m == _PUSH:
                d = ori[b, i]
                pen, pushed = _walk_forward(pos, box, b, i, d, penalty, True, size, done)
                if not pushed and _at_edge(pos[b, i, 0], pos[b, i, 1], d, size):
                    done[b, i] = True
            else:
                if m == 5:
                    ori[b, i] = (ori[b, i] + 3) & 3
                elif m == 6:
                    ori[b, i] = (ori[b, i] + 1) & 3
                done[b, i] = True
            reward += pen
        if big_pushing[b]:
            box[b, _BIG, 1] += 1
            if box[b, _BIG, 1] == size - 1:
                for i in range(n_agents):
                    if pushing[b, i]:
                        done[b, i] = True
        bonus, terminated = _deliver(box, b, size, small_reward, big_reward)
        reward_out[b] = reward + bonus
        term_out[b] = terminated
        # Busy agents keep their previous observation (spec 5.2).
        for i in range(n_agents):
            if done[b, i]:
                observe(pos, ori, box, obs, b, i, size)


@_jit
def micro_step(
    actions, pos, ori, pushing, big_pushing, box, done, cur_macro, obs,
    size, small_reward, big_reward, penalty, step_reward, clear_push_flags,
    reward_out, term_out,
):
    """One micro-env step for every env copy (spec 7)."""
    n_agents = pos.shape[1]
    for b in range(actions.shape[0]):
        reward = step_reward
        big_pushing[b] = False
        if clear_push_flags:
            for i in range(n_agents):
                pushing[b, i] = False
        # Joint-move trigger: real positions, the two cells directly south of the big box.
        left = box[b, _BIG, 0]
        below = box[b, _BIG, 1] - 1
        if (
            actions[b, 0] == 0 and actions[b, 1] == 0 and ori[b, 0] == 0 and ori[b, 1] == 0
            and pos[b, 0, 1] == below and pos[b, 1, 1] == below
            and ((pos[b, 0, 0] == left and pos[b, 1, 0] == left + 1)
                 or (pos[b, 0, 0] == left + 1 and pos[b, 1, 0] == left))
        ):
            pushing[b, 0] = True
            pushing[b, 1] = True
            big_pushing[b] = True
        for i in range(n_agents):
            a = actions[b, i]
            cur_macro[b, i] = a
            done[b, i] = True
            if pushing[b, i]:
                # Sticky per-agent flag (Q14): walks north, action ignored.
                pos[b, i, 1] += 1
                continue
            pen = 0.0
            if a == 0:
                pen, _ = _walk_forward(pos, box, b, i, ori[b, i], penalty, False, size, done)
            elif a == 1:
                ori[b, i] = (ori[b, i] + 3) & 3
            elif a == 2:
                ori[b, i] = (ori[b, i] + 1) & 3
            reward += pen
        if big_pushing[b]:
            box[b, _BIG, 1] += 1
        bonus, terminated = _deliver(box, b, size, small_reward, big_reward)
        reward_out[b] = reward + bonus
        term_out[b] = terminated
        for i in range(n_agents):
            observe(pos, ori, box, obs, b, i, size)
