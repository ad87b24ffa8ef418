"""The macro controller (spec 8.4, 8.6): macro-action -> primitive, and when a macro-action ends.

:func:`choose_primitive` is the decision-time rule (evaluated on the state and beliefs left by
the previous micro-step, targets read from the agent's belief); :func:`ends_after_step` the
post-step termination checks. Both keep the reference's quirks: the coordinate hacks (Q5),
truth-peeking termination (Q6), no timeout (Q9), the persistent chop counter (Q10), the
double interaction of "get plate" with chopped food in hand (Q11), and the large family's
missing deliver rules (Q4).
"""

from __future__ import annotations

from numba import njit

from macmarl_envs.overcooked.arrays import (
    MK_CHOP,
    MK_DELIVER,
    MK_GET_INGREDIENT,
    MK_GET_PLATE,
    MK_GO_COUNTER,
    MK_GO_KNIFE,
    MK_MOVE,
    MK_STAY,
)
from macmarl_envs.overcooked.belief import belief_grid, in_window
from macmarl_envs.overcooked.dynamics import first_at
from macmarl_envs.overcooked.layouts import AGENT, COUNTER, FLOOR, KNIFE
from macmarl_envs.overcooked.planner import ACTION_DX, ACTION_DY, STAY, first_move


@njit(cache=True, inline="always")
def _adjacent(x, y, tx, ty):
    return abs(x - tx) + abs(y - ty) == 1


@njit(cache=True, inline="always")
def target_entity(kind, arg, n_ing, n_pl, n_kn):
    """Entity index a get / go-to / deliver macro heads for."""
    if kind == MK_GET_INGREDIENT:
        return arg
    if kind == MK_GET_PLATE:
        return n_ing + arg
    if kind == MK_GO_KNIFE:
        return n_ing + n_pl + arg
    return n_ing + n_pl + n_kn


@njit(cache=True, inline="always")
def _unchopped_on_knife(pos, knives, chopped, n_ing, k0, n_kn, b, x, y):
    """Is (x, y) a knife holding an unchopped ingredient?"""
    k = first_at(pos, k0, n_kn, b, x, y)
    if k < 0:
        return False
    e = knives[b, k]
    return 0 <= e < n_ing and not chopped[b, e]


@njit(cache=True)
def choose_primitive(
    pos, grid, static, belief, holding, chopped, knives, macro, chop_count, kind_table, arg_table,
    counter_rows, n_ing, n_pl, n_kn, n, large, b, i, bgrid, scratch, visited,
):
    """Primitive for agent ``i`` of copy ``b`` and whether its macro ends now (decision time).

    ``bgrid`` (int8 [N*N]), ``scratch`` and ``visited`` are work arrays (see the planner).
    """
    size = static.shape[1]
    k0 = n_ing + n_pl
    d = k0 + n_kn
    m = macro[b, i]
    kind = kind_table[m]
    arg = arg_table[m]
    ax, ay = pos[b, d + 1 + i, 0], pos[b, d + 1 + i, 1]
    if kind == MK_STAY:
        return STAY, True
    if kind == MK_CHOP:
        for a in range(4):
            cx, cy = ax + ACTION_DX[a], ay + ACTION_DY[a]
            if grid[b, cx, cy] == KNIFE and _unchopped_on_knife(pos, knives, chopped, n_ing, k0, n_kn, b, cx, cy):
                chop_count[b, i] += 1
                if chop_count[b, i] >= 3:
                    chop_count[b, i] = 0
                    return a, True
                return a, False
        return STAY, True
    belief_grid(pos, belief, static, n_ing, k0, d, n, b, i, bgrid)
    if kind == MK_DELIVER and not large and ax == 1 and ay == 1 and bgrid[2 * size + 1] == AGENT:
        return 0, False  # D-hack (Q5)
    if kind == MK_GO_COUNTER:
        wall = size // 2
        for r in range(counter_rows.shape[0]):
            tx = counter_rows[r]
            if bgrid[tx * size + wall] == COUNTER:
                a = first_move(bgrid, size, ax, ay, tx, wall, scratch, visited)
                return a, _adjacent(ax, ay, tx, wall)
        return STAY, True
    if kind == MK_MOVE:
        cx, cy = ax + ACTION_DX[arg], ay + ACTION_DY[arg]
        if bgrid[cx * size + cy] == FLOOR:
            return arg, True
        return STAY, True
    e = target_entity(kind, arg, n_ing, n_pl, n_kn)
    tx, ty = belief[b, i, e, 0], belief[b, i, e, 1]
    visible = in_window(ax, ay, tx, ty)
    if kind == MK_GET_INGREDIENT and visible and first_at(pos, n_ing, n_pl, b, tx, ty) >= 0:
        return STAY, True  # it lies on a plate
    if tx == 1 and ty == 0 and ax == 3 and ay == 1 and bgrid[2 * size + 1] == AGENT:
        return 0, False  # KNIFE-hack (Q5)
    if bgrid[tx * size + ty] == AGENT and visible:
        return STAY, True  # carried by someone in view (or by itself)
    a = first_move(bgrid, size, ax, ay, tx, ty, scratch, visited)
    if a == STAY:
        return STAY, True
    done = False
    if _adjacent(ax, ay, tx, ty):
        done = True
        h = holding[b, i]
        if kind == MK_GET_PLATE and 0 <= h < n_ing:
            if chopped[b, h]:
                done = False  # puts the food on the plate first (Q11)
            else:
                a = STAY
        if kind == MK_GO_KNIFE and h < 0:
            a = STAY
        if kind == MK_GET_INGREDIENT and _unchopped_on_knife(pos, knives, chopped, n_ing, k0, n_kn, b, tx, ty):
            a = STAY
        if (kind == MK_GET_INGREDIENT or kind == MK_GET_PLATE) and (pos[b, e, 0] != tx or pos[b, e, 1] != ty):
            a = STAY
    return a, done


@njit(cache=True)
def ends_after_step(pos, belief, holding, chopped, macro, kind_table, arg_table, n_ing, n_pl, n_kn, large, b, i):
    """Post-step termination checks (spec 8.6) for an agent whose macro did not end at decision."""
    k0 = n_ing + n_pl
    a0 = k0 + n_kn + 1
    m = macro[b, i]
    kind = kind_table[m]
    arg = arg_table[m]
    if not (kind == MK_GO_KNIFE or kind == MK_GET_INGREDIENT or kind == MK_GET_PLATE or kind == MK_DELIVER):
        return False
    ax, ay = pos[b, a0 + i, 0], pos[b, a0 + i, 1]
    h = holding[b, i]
    e = target_entity(kind, arg, n_ing, n_pl, n_kn)
    tx, ty = belief[b, i, e, 0], belief[b, i, e, 1]
    near = _adjacent(ax, ay, tx, ty)
    done = False
    if kind == MK_GO_KNIFE:
        done = h < 0 and near
    elif kind == MK_GET_INGREDIENT:
        if near and first_at(pos, k0, n_kn, b, tx, ty) >= 0:
            if large:
                g = first_at(pos, 0, n_ing, b, tx, ty)
            else:
                g = arg if pos[b, arg, 0] == tx and pos[b, arg, 1] == ty else -1
            done = g >= 0 and not chopped[b, g]
    elif kind == MK_DELIVER and not large:
        done = h < 0 and near
    if (kind == MK_GET_INGREDIENT or kind == MK_GET_PLATE) and (pos[b, e, 0] != tx or pos[b, e, 1] != ty):
        done = True  # the item is no longer where believed (truth check, Q6)
    return done
