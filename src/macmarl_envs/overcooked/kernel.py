"""The compiled batched loops: one macro-env (or micro-env) step and the episode start, over copies.

A macro-env step of one copy (spec 8.3): ready agents adopt their new macro-action, every
agent picks its primitive from the state left by the previous step, the micro-step runs, the
beliefs update, the post-step termination checks run for agents still busy, and agents whose
macro-action ended get a fresh macro-observation (the others keep the cached one).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from macmarl_envs.overcooked.belief import belief_observation, macro_observation, update_beliefs
from macmarl_envs.overcooked.controller import choose_primitive, ends_after_step
from macmarl_envs.overcooked.dynamics import micro_step


@njit(cache=True)
def step_copies(S, R, actions, reward, terminated):
    """Advance every copy by one micro-step; writes ``reward`` [B] and ``terminated`` [B]."""
    n = R.n_agents
    size = R.size
    prim = np.empty(n, dtype=np.int64)
    processed = np.empty(n, dtype=np.bool_)
    chain = np.empty(3 * n, dtype=np.int64)
    bgrid = np.empty(size * size, dtype=np.int8)
    scratch = np.empty((6, size * size), dtype=np.int64)
    visited = np.empty(size * size, dtype=np.bool_)
    # Bind the arrays once: every attribute access on the tuple costs a refcount round trip.
    macro, ready = S.macro, S.ready
    micro = R.micro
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
                a, done = choose_primitive(S, R, b, i, bgrid, scratch, visited)
                prim[i] = a
                if done:
                    ready[b, i] = True
        r, correct = micro_step(S, R, b, prim, processed, chain)
        update_beliefs(S, R, b)
        if micro:
            for i in range(n):
                ready[b, i] = True
                belief_observation(S, R, b, i)
        else:
            for i in range(n):
                if not ready[b, i] and ends_after_step(S, R, b, i):
                    ready[b, i] = True
            for i in range(n):
                if ready[b, i]:
                    macro_observation(S, R, b, i)
        reward[b] = r
        terminated[b] = correct


@njit(cache=True)
def start_copies(S, R, idx, start_chopped):
    """Episode start of copies ``idx`` whose ``grid``, ``static`` and ``init`` are written."""
    n_ing = R.n_ingredients
    for t in range(idx.shape[0]):
        b = idx[t]
        S.pos[b] = S.init[b]
        for g in range(n_ing):
            S.chop[b, g] = 0
            S.chopped[b, g] = start_chopped
        S.plate_items[b] = 0
        S.holding[b] = -1
        S.knife_holds[b] = -1
        S.macro[b] = -1
        S.ready[b] = True
        S.chop_count[b] = 0
        for i in range(R.n_agents):
            S.belief[b, i] = S.pos[b]
            S.belief_progress[b, i] = 0.0
        update_beliefs(S, R, b)
        for i in range(R.n_agents):
            if R.micro:
                belief_observation(S, R, b, i)
            else:
                macro_observation(S, R, b, i)
