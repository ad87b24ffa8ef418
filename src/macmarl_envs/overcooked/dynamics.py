"""The Overcooked micro-step (spec section 5): movement, pick-up, chop, put-down, delivery.

One compiled call applies one primitive action per agent to env copy ``b`` and returns the
team reward and whether a correct dish was delivered. Agents are resolved in passes in index
order, deferring an agent that bumps into a not-yet-processed agent (trains move, swaps
swap, large-family closed rotations rotate); the ground-truth content grid is updated
exactly as the reference does, stacking oddities included (Q2).

The functions take the state arrays of :class:`~macmarl_envs.overcooked.arrays.Kitchen`
explicitly (``pos init grid chop chopped items holding knives``) plus the entity counts
``n_ing`` (ingredients), ``n_pl`` (plates), ``n_kn`` (knives): see ``arrays`` for why.
"""

from __future__ import annotations

from numba import njit

from macmarl_envs.overcooked.layouts import AGENT, COUNTER, DELIVERY, FLOOR, INGREDIENT0, KNIFE, PLATE
from macmarl_envs.overcooked.planner import ACTION_DX, ACTION_DY, STAY


@njit(cache=True, inline="always")
def move_entity(pos, items, n_ing, n_pl, b, e, x, y):
    """Put entity ``e`` at (x, y); a plate carries its contents along."""
    pos[b, e, 0] = x
    pos[b, e, 1] = y
    p = e - n_ing
    if 0 <= p < n_pl:
        for g in range(n_ing):
            if items[b, p, g] > 0:
                pos[b, g, 0] = x
                pos[b, g, 1] = y


@njit(cache=True, inline="always")
def move_agent(pos, items, holding, n_ing, n_pl, a0, b, i, x, y):
    """Agent ``i`` (entity ``a0 + i``) and what it holds to (x, y); not the content grid."""
    pos[b, a0 + i, 0] = x
    pos[b, a0 + i, 1] = y
    h = holding[b, i]
    if h >= 0:
        move_entity(pos, items, n_ing, n_pl, b, h, x, y)


@njit(cache=True, inline="always")
def first_at(pos, first, count, b, x, y):
    """Offset (0..count-1) of the first entity of ``first .. first+count-1`` at (x, y), or -1."""
    for k in range(count):
        if pos[b, first + k, 0] == x and pos[b, first + k, 1] == y:
            return k
    return -1


@njit(cache=True, inline="always")
def ingredient_at(pos, n_ing, large, b, x, y, code):
    """The ingredient an agent finds at a cell showing ingredient ``code``: small family = the
    one of that type; large family = the first in A..F order lying there, whatever the letter."""
    if not large:
        return code - INGREDIENT0
    return first_at(pos, 0, n_ing, b, x, y)


@njit(cache=True, inline="always")
def refresh_ingredient(pos, init, grid, chop, chopped, b, g):
    """Back to its start cell, unchopped, whatever lies there (Q2)."""
    x, y = init[b, g, 0], init[b, g, 1]
    pos[b, g, 0] = x
    pos[b, g, 1] = y
    chop[b, g] = 0
    chopped[b, g] = False
    grid[b, x, y] = INGREDIENT0 + g


@njit(cache=True)
def deliver(pos, init, grid, chop, chopped, items, n_ing, n_pl, n_kn, large, recipe, b, h):
    """The held entity ``h`` goes into the delivery cell: 1 = correct dish, 0 = wrong (refreshed)."""
    if h >= n_ing:  # a plate
        p = h - n_ing
        total = 0
        same_set = True
        recipe_count = 0
        n_recipe = 0
        for g in range(n_ing):
            total += items[b, p, g]
            if recipe[g]:
                n_recipe += 1
                recipe_count += items[b, p, g]
            if (items[b, p, g] > 0) != recipe[g]:
                same_set = False
        correct = recipe_count == n_recipe if large else same_set  # Q14: large counts
        if total > 0 and correct:
            d = n_ing + n_pl + n_kn
            move_entity(pos, items, n_ing, n_pl, b, h, pos[b, d, 0], pos[b, d, 1])
            return 1
        x, y = init[b, h, 0], init[b, h, 1]
        pos[b, h, 0] = x
        pos[b, h, 1] = y
        grid[b, x, y] = PLATE
        for g in range(n_ing):
            if items[b, p, g] > 0:
                items[b, p, g] = 0
                refresh_ingredient(pos, init, grid, chop, chopped, b, g)
        return 0
    refresh_ingredient(pos, init, grid, chop, chopped, b, h)
    return 0


@njit(cache=True)
def interact(
    pos, init, grid, chop, chopped, items, holding, knives, n_ing, n_pl, n_kn, large, recipe, b, i, cx, cy, code
):
    """Agent ``i`` bumps into the non-floor, non-agent cell (cx, cy).

    Returns 0 nothing special, 1 an ingredient of the recipe finished chopping, 2 correct
    delivery, 3 wrong delivery.
    """
    a = n_ing + n_pl + n_kn + 1 + i
    ax, ay = pos[b, a, 0], pos[b, a, 1]
    h = holding[b, i]
    k0 = n_ing + n_pl
    if h < 0:
        if code >= INGREDIENT0 or code == PLATE:
            if code >= INGREDIENT0:
                e = ingredient_at(pos, n_ing, large, b, cx, cy, code)
            else:
                p = first_at(pos, n_ing, n_pl, b, cx, cy)
                e = n_ing + p if p >= 0 else -1
            if e >= 0:
                holding[b, i] = e
                move_entity(pos, items, n_ing, n_pl, b, e, ax, ay)
                grid[b, cx, cy] = COUNTER
        elif code == KNIFE:
            k = first_at(pos, k0, n_kn, b, cx, cy)
            e = knives[b, k] if k >= 0 else -1
            if e >= n_ing or (e >= 0 and chopped[b, e]):
                holding[b, i] = e
                move_entity(pos, items, n_ing, n_pl, b, e, ax, ay)
                knives[b, k] = -1
            elif e >= 0:
                chop[b, e] += 1
                if chop[b, e] >= 3:
                    chopped[b, e] = True
                    if recipe[e]:
                        return 1
        return 0
    holds_plate = h >= n_ing
    if code == COUNTER:
        move_entity(pos, items, n_ing, n_pl, b, h, cx, cy)
        grid[b, cx, cy] = PLATE if holds_plate else INGREDIENT0 + h
        holding[b, i] = -1
    elif code == PLATE:
        q = first_at(pos, n_ing, n_pl, b, cx, cy)
        if not holds_plate and chopped[b, h] and q >= 0:
            move_entity(pos, items, n_ing, n_pl, b, h, cx, cy)
            items[b, q, h] += 1
            holding[b, i] = -1
    elif code == KNIFE:
        k = first_at(pos, k0, n_kn, b, cx, cy)
        if k >= 0:
            e = knives[b, k]
            if e < 0:
                move_entity(pos, items, n_ing, n_pl, b, h, cx, cy)
                knives[b, k] = h
                holding[b, i] = -1
            elif e < n_ing and holds_plate:
                if chopped[b, e]:
                    items[b, h - n_ing, e] += 1
                    move_entity(pos, items, n_ing, n_pl, b, e, ax, ay)
                    knives[b, k] = -1
            elif e >= n_ing and not holds_plate:
                if chopped[b, h]:
                    items[b, e - n_ing, h] += 1
                    holding[b, i] = e
                    move_entity(pos, items, n_ing, n_pl, b, e, ax, ay)
                    knives[b, k] = -1
    elif code == DELIVERY:
        holding[b, i] = -1
        return 2 if deliver(pos, init, grid, chop, chopped, items, n_ing, n_pl, n_kn, large, recipe, b, h) else 3
    elif code >= INGREDIENT0:
        g = ingredient_at(pos, n_ing, large, b, cx, cy, code)
        if holds_plate and g >= 0 and chopped[b, g]:
            items[b, h - n_ing, g] += 1
            move_entity(pos, items, n_ing, n_pl, b, g, ax, ay)
            grid[b, cx, cy] = COUNTER
    return 0


@njit(cache=True)
def try_rotation(pos, grid, items, holding, n_ing, n_pl, a0, n, b, i, prim, processed, chain):
    """Large family: does the chain of agents bumping into each other from ``i`` close a loop?
    If so everyone on it moves (content grid unchanged) and is marked processed."""
    length = 1
    chain[0] = i
    cur = i
    closed = False
    for _ in range(n):
        a = prim[cur]
        if a == STAY:
            break
        tx = pos[b, a0 + cur, 0] + ACTION_DX[a]
        ty = pos[b, a0 + cur, 1] + ACTION_DY[a]
        if grid[b, tx, ty] != AGENT:
            break
        nxt = first_at(pos, a0, n, b, tx, ty)
        if nxt < 0:
            break
        if nxt == i:
            closed = True
            break
        if length >= n:
            break
        chain[length] = nxt
        length += 1
        cur = nxt
    if not closed:
        return
    # Every target is the next agent's old cell: compute all before moving anyone.
    for k in range(length):
        j = chain[k]
        a = prim[j]
        chain[n + 2 * k] = pos[b, a0 + j, 0] + ACTION_DX[a]
        chain[n + 2 * k + 1] = pos[b, a0 + j, 1] + ACTION_DY[a]
    for k in range(length):
        j = chain[k]
        move_agent(pos, items, holding, n_ing, n_pl, a0, b, j, chain[n + 2 * k], chain[n + 2 * k + 1])
        processed[j] = True


@njit(cache=True)
def micro_step(
    pos, init, grid, chop, chopped, items, holding, knives, n_ing, n_pl, n_kn, n, large, recipe, rewards,
    b, prim, processed, chain,
):
    """Apply primitives ``prim`` [n] to env copy ``b``; returns (team reward, correct delivery).

    ``rewards`` = (step penalty, subtask, correct delivery, wrong delivery); ``processed``
    (bool [n]) and ``chain`` (int64 [3n]) are work arrays.
    """
    a0 = n_ing + n_pl + n_kn + 1
    reward = rewards[0]
    done = False
    for i in range(n):
        processed[i] = False
    n_done = 0
    while n_done < n:
        before = n_done
        for i in range(n):
            if processed[i]:
                continue
            processed[i] = True
            a = prim[i]
            if a == STAY:
                continue
            x, y = pos[b, a0 + i, 0], pos[b, a0 + i, 1]
            cx, cy = x + ACTION_DX[a], y + ACTION_DY[a]
            code = grid[b, cx, cy]
            if code == AGENT:
                j = first_at(pos, a0, n, b, cx, cy)
                if j < 0 or processed[j]:
                    continue
                processed[i] = False
                aj = prim[j]
                if aj != STAY and cx + ACTION_DX[aj] == x and cy + ACTION_DY[aj] == y:
                    move_agent(pos, items, holding, n_ing, n_pl, a0, b, i, cx, cy)
                    move_agent(pos, items, holding, n_ing, n_pl, a0, b, j, x, y)
                    processed[i] = True
                    processed[j] = True
                elif large:
                    try_rotation(pos, grid, items, holding, n_ing, n_pl, a0, n, b, i, prim, processed, chain)
            elif code == FLOOR:
                grid[b, x, y] = FLOOR
                move_agent(pos, items, holding, n_ing, n_pl, a0, b, i, cx, cy)
                grid[b, cx, cy] = AGENT
            else:
                event = interact(
                    pos, init, grid, chop, chopped, items, holding, knives, n_ing, n_pl, n_kn, large, recipe,
                    b, i, cx, cy, code,
                )
                if event == 1:
                    reward += rewards[1]
                elif event == 2:
                    reward += rewards[2]
                    done = True
                elif event == 3:
                    reward += rewards[3]
        n_done = 0
        for i in range(n):
            if processed[i]:
                n_done += 1
        if n_done == before:  # nobody can move any more (Q15 guard against an endless loop)
            break
    return reward, done
