"""``build_batch`` (numba kernels) against a plain-Python statement of the squeeze, bit for bit,
on random episodes and on episodes recorded from every env family."""

from __future__ import annotations

import numpy as np
import pytest
import torch

import macmarl_envs
from macmarl.buffer import Episode, build_batch
from macmarl.networks.actor import StackedActor
from macmarl.runner import Runner


def _discounted(reward, start, stop, gamma):
    acc = 0.0
    for u in range(start, stop):
        acc += float(reward[u]) * gamma ** float(u - start)
    return acc


def _oracle(episodes, gamma):
    """Field by field, the module docstring of ``macmarl.buffer`` as Python loops over one episode."""
    rows = []
    for ep in episodes:
        T, N = ep.length, ep.ready.shape[1]
        points = [t for t in range(T + 1) if t == 0 or ep.ready[t].any()]
        if len(points) < 2:
            continue
        row = {"points": points, "terminated": bool(ep.terminated and points[-1] == T),
               "seg_reward": [_discounted(ep.reward, a, b, gamma) for a, b in zip(points, points[1:])],
               "agents": []}
        for i in range(N):
            own = [t for t in range(T + 1) if ep.ready[t, i]]
            macros = []
            for s, nxt in zip(own, own[1:]):
                end = nxt - 1
                macros.append({"s": s, "end": end, "seg": points.index(s),
                               "end_seg": max(j for j, p in enumerate(points) if p <= end),
                               "rew": _discounted(ep.reward, s, end + 1, gamma), "act": int(ep.actions[s, i]),
                               "obs": ep.obs[s, i], "mask": None if ep.action_mask is None else ep.action_mask[s, i] > 0})
            row["agents"].append(macros)
        rows.append((ep, row))
    return rows


def _check(episodes, gamma):
    b = build_batch(episodes, gamma)
    rows = _oracle(episodes, gamma)
    assert b.num_episodes == len(rows)
    for e, (ep, row) in enumerate(rows):
        p = row["points"]
        n = len(p)
        assert b.point_time[e, :n].tolist() == [t + 1 for t in p] and not b.point_time[e, n:].any()
        assert b.point_valid[e].tolist() == [j < n for j in range(b.point_valid.shape[1])]
        np.testing.assert_array_equal(b.point_obs[e, :n].numpy(), ep.obs[p])
        assert b.point_start[e, 0].all()
        np.testing.assert_array_equal(b.point_start[e, 1:n].numpy(), ep.ready[p[1:]])
        assert b.seg_reward[e, : n - 1].tolist() == row["seg_reward"]  # exact
        assert b.seg_len[e, : n - 1].tolist() == np.diff(p).tolist()
        assert b.seg_start_step[e, : n - 1].tolist() == p[:-1]
        assert bool(b.terminated[e]) == row["terminated"]
        for i, macros in enumerate(row["agents"]):
            m = len(macros)
            assert int(b.agent_valid[i, e].sum()) == m and b.agent_valid[i, e, :m].all()
            for k, mac in enumerate(macros):
                assert int(b.agent_time[i, e, k]) == mac["s"] + 1
                assert int(b.agent_end_step[i, e, k]) == mac["end"]
                assert int(b.agent_len[i, e, k]) == mac["end"] - mac["s"] + 1
                assert int(b.agent_seg[i, e, k]) == mac["seg"] and int(b.agent_end_seg[i, e, k]) == mac["end_seg"]
                assert float(b.agent_reward[i, e, k]) == mac["rew"]  # exact
                assert int(b.agent_action[i, e, k]) == mac["act"]
                np.testing.assert_array_equal(b.agent_obs[i, e, k].numpy(), mac["obs"])
                if mac["mask"] is not None:
                    np.testing.assert_array_equal(b.agent_mask[i, e, k].numpy(), mac["mask"])
    return b


def _random_episode(rng, N=3, D=2, A=4, masked=False):
    T = int(rng.integers(1, 30))
    ready = rng.random((T + 1, N)) < 0.3
    ready[0] = rng.random(N) < 0.9
    actions = np.where(ready[:T], rng.integers(0, A, (T, N)), -1)
    mask = rng.integers(0, 2, (T + 1, N, A)).astype(np.int8) if masked else None
    return Episode(rng.standard_normal((T + 1, N, D)).astype(np.float32), ready, actions,
                   rng.standard_normal(T), bool(rng.random() < 0.5), False, mask)


@pytest.mark.parametrize("masked", [False, True])
def test_random_episodes_match_the_oracle(masked):
    rng = np.random.default_rng(7)
    for _ in range(40):
        episodes = [_random_episode(rng, masked=masked) for _ in range(int(rng.integers(1, 6)))]
        if not _oracle(episodes, 0.97):
            with pytest.raises(ValueError, match="no episode"):
                build_batch(episodes, 0.97)
            continue
        _check(episodes, 0.97)


@pytest.mark.parametrize("name", ["bp10", "bp6_micro", "ovcA7", "ovcA11_N6"])
def test_recorded_episodes_match_the_oracle(name):
    core = macmarl_envs.make_vec(name, 4)
    torch.manual_seed(0)
    actor = StackedActor(core.n_agents, core.obs_dim, core.n_actions, (8, 8), 8, core.max_cycles)
    runner = Runner(core, actor, np.random.default_rng(0), 0.99, "continuous")
    got = runner.collect(6, eps=1.0)
    b = _check(got.episodes, 0.99)
    assert b.num_episodes == len(got.episodes)


def test_a_ready_agent_without_an_action_is_refused():
    ep = _random_episode(np.random.default_rng(1))
    ep.ready[:] = True
    ep.actions[0, 0] = -1
    with pytest.raises(ValueError, match="inconsistent ready flags"):
        build_batch([ep], 0.9)
