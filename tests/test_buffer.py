"""The rollout buffer: recording, decision points, segments, per-agent sequences, filtering."""

import numpy as np
import pytest

from macmarl.buffer import Episode, RolloutBuffer, build_batch
from train_toy_env import ToyMacroCore

G = 0.9


def _hand_episode(final_ready=(0, 0), terminated=True):
    # s_t for t = 0..6 (row 6 = after the last step); N = 2 agents, T = 6.
    ready = np.array([[1, 1], [0, 0], [1, 0], [0, 0], [0, 1], [1, 0], final_ready], bool)
    obs = np.arange(7 * 2 * 1, dtype=np.float32).reshape(7, 2, 1)
    actions = np.where(ready[:6], np.array([[3, 4], [0, 0], [5, 0], [0, 0], [0, 6], [7, 0]]), -1)
    reward = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    return Episode(obs, ready, actions, reward, terminated, not terminated)


def test_squeezing_of_a_hand_built_episode():
    b = build_batch([_hand_episode()], G)
    # points 0, 2, 4, 5; step 6 is no joint done step, so the tail [5] is dropped
    assert b.point_time[0].tolist() == [1, 3, 5, 6]
    assert b.seg_len[0].tolist() == [2, 2, 1]
    np.testing.assert_allclose(b.seg_reward[0].numpy(), [1 + G * 2, 3 + G * 4, 5])
    assert not b.terminated[0]  # termination inside the dropped partial segment: bootstrap from V(l_K)
    np.testing.assert_array_equal(b.point_obs[0, :, :, 0].numpy(), [[0, 1], [4, 5], [8, 9], [10, 11]])
    assert b.point_start[0].tolist() == [[True, True], [True, False], [False, True], [True, False]]
    # agent 0: starts 0 and 2 complete, start 5 unfinished (dropped); agent 1: start 0 only
    assert b.agent_valid[0, 0].tolist() == [True, True] and b.agent_valid[1, 0].tolist() == [True, False]
    assert b.agent_action[0, 0].tolist() == [3, 5] and b.agent_action[1, 0, 0] == 4
    assert b.agent_time[0, 0].tolist() == [1, 3] and b.agent_time[1, 0, 0] == 1
    assert b.agent_seg[0, 0].tolist() == [0, 1] and b.agent_end_seg[0, 0].tolist() == [0, 2]
    assert b.agent_end_seg[1, 0, 0] == 1 and b.agent_end_step[1, 0, 0] == 3
    assert b.agent_len[0, 0].tolist() == [2, 3] and b.agent_len[1, 0, 0] == 4
    np.testing.assert_allclose(b.agent_reward[0, 0].numpy(), [1 + G * 2, 3 + G * 4 + G * G * 5])
    np.testing.assert_allclose(b.agent_obs[0, 0, :, 0].numpy(), [0, 4])


def test_last_joint_done_step_counts_and_termination_is_kept():
    b = build_batch([_hand_episode(final_ready=(1, 0), terminated=True)], G)
    assert b.point_time[0].tolist() == [1, 3, 5, 6, 7]
    assert b.seg_len[0].tolist() == [2, 2, 1, 1] and b.terminated[0]
    assert b.agent_valid[0, 0].sum() == 3  # agent 0's macro-action started at 5 finished at the last step
    assert b.agent_valid[1, 0].sum() == 1  # agent 1's started at 4 is still running


def test_episodes_are_padded_together_and_untrainable_ones_dropped():
    busy = Episode(np.zeros((4, 2, 1), np.float32), np.array([[1, 1], [0, 0], [0, 0], [0, 0]], bool),
                   np.array([[1, 1], [-1, -1], [-1, -1]]), np.zeros(3), False, True)
    b = build_batch([_hand_episode(), busy, _hand_episode((1, 1))], G)
    assert b.num_episodes == 2  # the all-busy episode has no complete joint segment
    assert b.seg_valid.tolist() == [[True, True, True, False], [True, True, True, True]]
    assert b.point_valid[0].tolist() == [True, True, True, True, False]
    with pytest.raises(ValueError, match="no episode"):
        build_batch([busy], G)


def test_recording_matches_the_core_step_by_step():
    core = ToyMacroCore(num_envs=3, max_cycles=12)
    obs, ready = core.reset(seed=1)
    buf = RolloutBuffer(3, core.n_agents, core.obs_dim, core.max_cycles)
    buf.start(obs, ready)
    rng = np.random.default_rng(0)
    log = {b: [] for b in range(3)}
    n_ended = 0
    for _ in range(60):
        acts = np.where(core.ready, rng.integers(0, core.n_actions, (3, core.n_agents)), -1)
        before = core.ready
        res = core.step(acts)
        for b in range(3):
            log[b].append((before[b].copy(), acts[b].copy(), res.reward[b]))
        buf.add(acts, res.reward, res.final_obs, res.final_ready, res.terminated, res.truncated, res.obs, res.ready)
        ended = np.flatnonzero(res.done)
        n_ended += ended.size
        for j, b in enumerate(ended):
            ep = buf.completed[len(buf.completed) - len(ended) + j]  # appended in env order
            steps = log[b]
            assert ep.length == len(steps)
            np.testing.assert_array_equal(ep.ready[:-1], np.array([s[0] for s in steps]))
            np.testing.assert_array_equal(ep.actions, np.array([s[1] for s in steps]))
            np.testing.assert_allclose(ep.reward, [s[2] for s in steps])
            np.testing.assert_array_equal(ep.ready[-1], res.final_ready[b])
            np.testing.assert_array_equal(ep.obs[-1], res.final_obs[b])
            assert ep.terminated == bool(res.terminated[b]) and ep.ready[0].all()
            log[b] = []
    assert n_ended > 3 and len(buf.completed) == n_ended  # every ended episode is kept, none twice
    episodes = buf.pop_completed()
    batch = build_batch(episodes, G)
    # Oracle: an agent's macro-actions are the actions it sent when ready, except one still running
    # at the end (no later ready flag, the final row T included).
    kept = [ep for ep in episodes if ep.ready[1:].any()]  # at least one complete joint segment
    assert batch.num_episodes == len(kept)
    for e, ep in enumerate(kept):
        for i in range(core.n_agents):
            starts = np.flatnonzero(ep.ready[:-1, i])
            done = [t for t in starts if ep.ready[t + 1:, i].any()]
            n = int(batch.agent_valid[i, e].sum())
            assert n == len(done) and bool(batch.agent_valid[i, e, n:].any()) is False
            assert batch.agent_action[i, e, :n].tolist() == ep.actions[done, i].tolist()
            assert batch.agent_time[i, e, :n].tolist() == [t + 1 for t in done]


def test_bad_sizes_are_refused():
    with pytest.raises(ValueError, match="positive sizes"):
        RolloutBuffer(0, 2, 3, 10)
