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
from macmarl_envs.overcooked.dynamics import knife_at
from macmarl_envs.overcooked.layouts import AGENT, COUNTER, FLOOR, KNIFE
from macmarl_envs.overcooked.planner import ACTION_DX, ACTION_DY, STAY, first_move


@njit(cache=True, inline="always")
def _adjacent(x, y, tx, ty):
    return abs(x - tx) + abs(y - ty) == 1


@njit(cache=True, inline="always")
def target_entity(R, kind, arg):
    """Entity index a get / go-to / deliver macro heads for."""
    if kind == MK_GET_INGREDIENT:
        return arg
    if kind == MK_GET_PLATE:
        return R.n_ingredients + arg
    if kind == MK_GO_KNIFE:
        return R.n_ingredients + R.n_plates + arg
    return R.n_ingredients + R.n_plates + R.n_knives


@njit(cache=True, inline="always")
def _unchopped_on_knife(S, R, b, k):
    if k < 0:
        return False
    e = S.knife_holds[b, k]
    return 0 <= e < R.n_ingredients and not S.chopped[b, e]


@njit(cache=True, inline="always")
def choose_primitive(S, R, b, i, bgrid, scratch, visited):
    """Primitive for agent ``i`` of copy ``b`` and whether its macro ends now (decision time)."""
    # Bind the arrays once: every attribute access on the tuple costs a refcount round trip.
    pos, grid = S.pos, S.grid
    n = R.size
    n_ing = R.n_ingredients
    a0 = n_ing + R.n_plates + R.n_knives + 1
    m = S.macro[b, i]
    kind = R.macro_kind[m]
    arg = R.macro_arg[m]
    ax, ay = pos[b, a0 + i, 0], pos[b, a0 + i, 1]
    if kind == MK_STAY:
        return STAY, True
    if kind == MK_CHOP:
        for a in range(4):
            cx, cy = ax + ACTION_DX[a], ay + ACTION_DY[a]
            if grid[b, cx, cy] == KNIFE and _unchopped_on_knife(S, R, b, knife_at(S, R, b, cx, cy)):
                S.chop_count[b, i] += 1
                if S.chop_count[b, i] >= 3:
                    S.chop_count[b, i] = 0
                    return a, True
                return a, False
        return STAY, True
    belief_grid(S, R, b, i, bgrid)
    if kind == MK_DELIVER and not R.large and ax == 1 and ay == 1 and bgrid[2 * n + 1] == AGENT:
        return 0, False  # D-hack (Q5)
    if kind == MK_GO_COUNTER:
        wall = n // 2
        for r in range(R.counter_rows.shape[0]):
            tx = R.counter_rows[r]
            if bgrid[tx * n + wall] == COUNTER:
                a = first_move(bgrid, n, ax, ay, tx, wall, scratch, visited)
                return a, _adjacent(ax, ay, tx, wall)
        return STAY, True
    if kind == MK_MOVE:
        cx, cy = ax + ACTION_DX[arg], ay + ACTION_DY[arg]
        if bgrid[cx * n + cy] == FLOOR:
            return arg, True
        return STAY, True
    e = target_entity(R, kind, arg)
    tx, ty = S.belief[b, i, e, 0], S.belief[b, i, e, 1]
    visible = in_window(ax, ay, tx, ty)
    if kind == MK_GET_INGREDIENT and visible:
        for p in range(R.n_plates):
            if pos[b, n_ing + p, 0] == tx and pos[b, n_ing + p, 1] == ty:
                return STAY, True  # it lies on a plate
    if tx == 1 and ty == 0 and ax == 3 and ay == 1 and bgrid[2 * n + 1] == AGENT:
        return 0, False  # KNIFE-hack (Q5)
    if bgrid[tx * n + ty] == AGENT and visible:
        return STAY, True  # carried by someone in view (or by itself)
    a = first_move(bgrid, n, ax, ay, tx, ty, scratch, visited)
    if a == STAY:
        return STAY, True
    done = False
    if _adjacent(ax, ay, tx, ty):
        done = True
        h = S.holding[b, i]
        if kind == MK_GET_PLATE and 0 <= h < n_ing:
            if S.chopped[b, h]:
                done = False  # puts the food on the plate first (Q11)
            else:
                a = STAY
        if kind == MK_GO_KNIFE and h < 0:
            a = STAY
        if kind == MK_GET_INGREDIENT and _unchopped_on_knife(S, R, b, knife_at(S, R, b, tx, ty)):
            a = STAY
        if (kind == MK_GET_INGREDIENT or kind == MK_GET_PLATE) and (
            pos[b, e, 0] != tx or pos[b, e, 1] != ty
        ):
            a = STAY
    return a, done


@njit(cache=True, inline="always")
def ends_after_step(S, R, b, i):
    """Post-step termination checks (spec 8.6) for an agent whose macro did not end at decision."""
    pos = S.pos
    n_ing = R.n_ingredients
    a0 = n_ing + R.n_plates + R.n_knives + 1
    m = S.macro[b, i]
    kind = R.macro_kind[m]
    arg = R.macro_arg[m]
    ax, ay = pos[b, a0 + i, 0], pos[b, a0 + i, 1]
    h = S.holding[b, i]
    done = False
    if kind == MK_GO_KNIFE or kind == MK_GET_INGREDIENT or kind == MK_GET_PLATE or kind == MK_DELIVER:
        e = target_entity(R, kind, arg)
        tx, ty = S.belief[b, i, e, 0], S.belief[b, i, e, 1]
        near = _adjacent(ax, ay, tx, ty)
        if kind == MK_GO_KNIFE:
            done = h < 0 and near
        elif kind == MK_GET_INGREDIENT:
            if near and knife_at(S, R, b, tx, ty) >= 0:
                g = -1
                if R.large:
                    for c in range(n_ing):
                        if pos[b, c, 0] == tx and pos[b, c, 1] == ty:
                            g = c
                            break
                elif pos[b, arg, 0] == tx and pos[b, arg, 1] == ty:
                    g = arg
                if g >= 0 and not S.chopped[b, g]:
                    done = True
        elif kind == MK_DELIVER and not R.large:
            done = h < 0 and near
        if (kind == MK_GET_INGREDIENT or kind == MK_GET_PLATE) and (pos[b, e, 0] != tx or pos[b, e, 1] != ty):
            done = True  # the item is no longer where believed (truth check, Q6)
    return done
