"""The compiled batched loops: one macro-env (or micro-env) step, the episode start, the state.

A macro-env step of one copy (spec 8.3): ready agents adopt their new macro-action, every
agent picks its primitive from the state left by the previous step, the micro-step runs, the
beliefs update, the post-step termination checks run for agents still busy, and agents whose
macro-action ended get a fresh macro-observation (the others keep the cached one).

These are the only compiled functions that take the ``Kitchen`` / ``Rules`` tuples; they
unpack them once (see ``arrays``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from macmarl_envs.overcooked.arrays import MK_STAY
from macmarl_envs.overcooked.belief import belief_observation, macro_observation, truth_vector, update_beliefs
from macmarl_envs.overcooked.controller import choose_primitive, ends_after_step
from macmarl_envs.overcooked.dynamics import micro_step
from macmarl_envs.overcooked.planner import STAY


@njit(cache=True)
def step_copies(S, R, actions, reward, terminated):
    """Advance every copy by one micro-step; writes ``reward`` [B] and ``terminated`` [B]."""
    pos, init, grid, static, chop, chopped = S.pos, S.init, S.grid, S.static, S.chop, S.chopped
    items, holding, knives, macro, ready = S.plate_items, S.holding, S.knife_holds, S.macro, S.ready
    chop_count, belief, progress, obs, executed = S.chop_count, S.belief, S.belief_progress, S.obs, S.primitive
    n_ing, n_pl, n_kn, n, large, micro = R.n_ingredients, R.n_plates, R.n_knives, R.n_agents, R.large, R.micro
    kind_table, arg_table, counter_rows = R.macro_kind, R.macro_arg, R.counter_rows
    recipe, rewards = R.recipe, R.rewards
    coord, chop_value, one_hot = R.coord, R.chop_value, R.one_hot
    a0 = n_ing + n_pl + n_kn + 1
    size = R.size
    prim = np.empty(n, dtype=np.int64)
    processed = np.empty(n, dtype=np.bool_)
    chain = np.empty(3 * n, dtype=np.int64)
    bgrid = np.empty(size * size, dtype=np.int8)
    scratch = np.empty((6, size * size), dtype=np.int64)
    visited = np.empty(size * size, dtype=np.bool_)
    for b in range(actions.shape[0]):
        if micro:
            for i in range(n):
                prim[i] = actions[b, i]
                macro[b, i] = actions[b, i]
        else:
            for i in range(n):
                if ready[b, i]:
                    macro[b, i] = actions[b, i]
                    ready[b, i] = False
            for i in range(n):
                if kind_table[macro[b, i]] == MK_STAY:  # the commonest macro: skip the call
                    prim[i] = STAY
                    ready[b, i] = True
                    continue
                a, done = choose_primitive(
                    pos, grid, static, belief, holding, chopped, knives, macro, chop_count, kind_table, arg_table,
                    counter_rows, n_ing, n_pl, n_kn, n, large, b, i, bgrid, scratch, visited,
                )
                prim[i] = a
                if done:
                    ready[b, i] = True
        r, correct = micro_step(
            pos, init, grid, chop, chopped, items, holding, knives, n_ing, n_pl, n_kn, n, large, recipe, rewards,
            b, prim, processed, chain,
        )
        update_beliefs(pos, init, chop, belief, progress, n_ing, a0, n, micro, b)
        for i in range(n):
            if micro:
                ready[b, i] = True
                belief_observation(belief, progress, coord, n_ing, a0 + n, one_hot, b, i, obs)
            else:
                if not ready[b, i] and ends_after_step(
                    pos, belief, holding, chopped, macro, kind_table, arg_table, n_ing, n_pl, n_kn, large, b, i
                ):
                    ready[b, i] = True
                if ready[b, i]:
                    macro_observation(pos, chop, coord, chop_value, n_ing, a0, n, one_hot, b, i, obs)
        for i in range(n):
            executed[b, i] = prim[i]
        reward[b] = r
        terminated[b] = correct


@njit(cache=True)
def start_copies(S, R, idx, start_chopped):
    """Episode start of copies ``idx`` whose ``grid``, ``static`` and ``init`` are written."""
    pos, init, chop, chopped = S.pos, S.init, S.chop, S.chopped
    belief, progress, obs = S.belief, S.belief_progress, S.obs
    n_ing, n, micro, one_hot = R.n_ingredients, R.n_agents, R.micro, R.one_hot
    coord, chop_value = R.coord, R.chop_value
    a0 = n_ing + R.n_plates + R.n_knives + 1
    for t in range(idx.shape[0]):
        b = idx[t]
        pos[b] = init[b]
        for g in range(n_ing):
            chop[b, g] = 0
            chopped[b, g] = start_chopped
        S.plate_items[b] = 0
        S.holding[b] = -1
        S.knife_holds[b] = -1
        S.macro[b] = -1
        S.ready[b] = True
        S.chop_count[b] = 0
        S.primitive[b] = -1
        for i in range(n):
            belief[b, i] = pos[b]
            progress[b, i] = 0.0
        update_beliefs(pos, init, chop, belief, progress, n_ing, a0, n, micro, b)
        for i in range(n):
            if micro:
                belief_observation(belief, progress, coord, n_ing, a0 + n, one_hot, b, i, obs)
            else:
                macro_observation(pos, chop, coord, chop_value, n_ing, a0, n, one_hot, b, i, obs)


@njit(cache=True)
def global_state(S, R, out):
    """The truth vector of every copy into ``out`` [B, state_dim] (spec 9.3; Q18 for large)."""
    n_ent = R.n_ingredients + R.n_plates + R.n_knives + 1 + R.n_agents
    rows = out.reshape(out.shape[0], 1, out.shape[1])
    pos, chop, coord, chop_value = S.pos, S.chop, R.coord, R.chop_value
    for b in range(out.shape[0]):
        truth_vector(pos, chop, coord, chop_value, R.n_ingredients, n_ent, b, rows, 0, 0, 0, True)
