"""What each agent sees and remembers (spec 7, 9): beliefs, belief grids, observations, state.

* Beliefs: one remembered position (and chop progress) per entity per agent, refreshed from
  the truth inside the 5x5 window, reset to the entity's start cell when the agent looks at
  the remembered cell and the entity is gone (phantoms, Q7), remembered progress divided by
  3 every step out of view (Q8).
* The belief grid (static grid + believed entities + the agent itself) is what the macro
  controller plans on.
* The macro-observation is built from the truth inside the window; the micro-observation is
  the belief vector; the global state is the truth everywhere.

Entity layout: ``n_ing`` ingredients, then plates from ``p0``, knives from ``k0``, the
delivery point ``d`` and the agents from ``d + 1``.
"""

from __future__ import annotations

from numba import njit

from macmarl_envs.overcooked.layouts import AGENT, DELIVERY, INGREDIENT0, KNIFE, PLATE

VISION = 2


@njit(cache=True, inline="always")
def in_window(ax, ay, x, y):
    return abs(x - ax) <= VISION and abs(y - ay) <= VISION


@njit(cache=True)
def update_beliefs(pos, init, chop, belief, progress, n_ing, a0, n, track_progress, b):
    """The end-of-micro-step belief update of every agent of copy ``b``.

    Remembered chop progress only feeds the micro-observation, so the macro env skips it.
    """
    for i in range(n):
        ax, ay = pos[b, a0 + i, 0], pos[b, a0 + i, 1]
        for e in range(a0 + n):
            x, y = pos[b, e, 0], pos[b, e, 1]
            if in_window(ax, ay, x, y):
                belief[b, i, e, 0] = x
                belief[b, i, e, 1] = y
                if track_progress and e < n_ing:
                    progress[b, i, e] = chop[b, e] / 3
            else:
                if in_window(ax, ay, belief[b, i, e, 0], belief[b, i, e, 1]):
                    belief[b, i, e, 0] = init[b, e, 0]
                    belief[b, i, e, 1] = init[b, e, 1]
                if track_progress and e < n_ing:
                    progress[b, i, e] = progress[b, i, e] / 3


@njit(cache=True)
def belief_grid(pos, belief, static, n_ing, k0, d, n, b, i, out):
    """Agent ``i``'s belief grid of copy ``b`` into ``out`` [N * N] (cell (x, y) at x * N + y).

    Entities are written in entity order (ingredient < plate < knife < delivery < agent: a
    later one overwrites an earlier one on the same cell), then the agent itself.
    """
    size = static.shape[1]
    for x in range(size):
        for y in range(size):
            out[x * size + y] = static[b, x, y]
    for e in range(d + 1 + n):
        if e < n_ing:
            code = INGREDIENT0 + e
        elif e < k0:
            code = PLATE
        elif e < d:
            code = KNIFE
        elif e == d:
            code = DELIVERY
        else:
            code = AGENT
        out[belief[b, i, e, 0] * size + belief[b, i, e, 1]] = code
    out[pos[b, d + 1 + i, 0] * size + pos[b, d + 1 + i, 1]] = AGENT


@njit(cache=True, inline="always")
def truth_vector(pos, chop, coord, chop_value, n_ing, n_ent, b, out, row, ax, ay, everywhere):
    """Normalized truth of every entity into ``out[b, row]`` (zeros outside the window around
    (ax, ay) unless ``everywhere``): x/N, y/N (+ c/3 for ingredients). Returns its length.

    ``out`` is indexed directly rather than through a row view: views cost refcounts."""
    k = 0
    for e in range(n_ent):
        x, y = pos[b, e, 0], pos[b, e, 1]
        width = 3 if e < n_ing else 2
        if everywhere or in_window(ax, ay, x, y):
            out[b, row, k] = coord[x]
            out[b, row, k + 1] = coord[y]
            if e < n_ing:
                out[b, row, k + 2] = chop_value[chop[b, e]]
        else:
            for w in range(width):
                out[b, row, k + w] = 0.0
        k += width
    return k


@njit(cache=True)
def macro_observation(pos, chop, coord, chop_value, n_ing, a0, n, one_hot, b, i, obs):
    """Agent ``i``'s macro-observation (spec 9.1) into ``obs[b, i]``."""
    ax, ay = pos[b, a0 + i, 0], pos[b, a0 + i, 1]
    k = truth_vector(pos, chop, coord, chop_value, n_ing, a0 + n, b, obs, i, ax, ay, False)
    for w in range(k, obs.shape[2]):
        obs[b, i, w] = 0.0
    if one_hot >= 0:
        obs[b, i, one_hot] = 1.0


@njit(cache=True)
def belief_observation(belief, progress, coord, n_ing, n_ent, one_hot, b, i, obs):
    """Agent ``i``'s micro-observation (spec 9.2: the normalized belief vector) into ``obs[b, i]``."""
    k = 0
    for e in range(n_ent):
        obs[b, i, k] = coord[belief[b, i, e, 0]]
        obs[b, i, k + 1] = coord[belief[b, i, e, 1]]
        if e < n_ing:
            obs[b, i, k + 2] = progress[b, i, e]
            k += 3
        else:
            k += 2
    for w in range(k, obs.shape[2]):
        obs[b, i, w] = 0.0
    if one_hot >= 0:
        obs[b, i, one_hot] = 1.0
