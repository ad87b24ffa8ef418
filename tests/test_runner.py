"""The runner: one actor call per step with a ready agent, -1 for busy agents, recurrent state
advanced only on own macro-observations, the two collection protocols, evaluation, and the
PettingZoo adapter (asynchronous with macro_ready, synchronous without)."""

import numpy as np
import pytest
import torch
from gymnasium import spaces
from pettingzoo import ParallelEnv

import macmarl_envs
from macmarl.buffer import build_batch
from macmarl.networks import StackedActor
from macmarl.networks.actor import mixed_probs
from macmarl_envs.adapter import ParallelEnvCore
from macmarl.runner import Runner
from train_toy_env import ToyMacroCore


def _actor(core, seed=0):
    torch.manual_seed(seed)
    return StackedActor(core.n_agents, core.obs_dim, core.n_actions, (8, 8), 8, core.max_cycles)


class _Spy:
    """Wraps the runner's fused actor step and core.step to record what the runner does."""

    def __init__(self, runner):
        self.calls, self.sent, self.probs = 0, [], []
        fused = runner._fused
        actor_step, core_step = fused.step, runner.core.step

        def spy_actor(*args):
            self.calls += 1
            actions = actor_step(*args)
            self.probs.append(fused.probs.copy())
            return actions

        def spy_core(actions):
            self.sent.append((np.array(actions), runner.core.ready))
            return core_step(actions)

        fused.step = spy_actor
        runner.core.step = spy_core


def test_actor_called_only_when_an_agent_is_ready_and_busy_agents_send_minus_one():
    core = ToyMacroCore(num_envs=2, max_cycles=15)
    core.reset(seed=3)
    runner = Runner(core, _actor(core), np.random.default_rng(0), 0.9)
    spy = _Spy(runner)
    runner.collect(4, eps=0.5)
    any_ready = [ready.any() for _, ready in spy.sent]
    assert spy.calls == sum(any_ready) and not all(any_ready)  # the toy has all-busy steps
    for actions, ready in spy.sent:
        assert np.all(actions[~ready] == -1) and np.all(actions[ready] >= 0)


def test_recurrent_state_advances_once_per_own_macro_observation():
    core = ToyMacroCore(num_envs=1, max_cycles=15)
    core.reset(seed=5)
    actor = _actor(core, 1)
    runner = Runner(core, actor, np.random.default_rng(0), 0.9)
    spy = _Spy(runner)
    got = runner.collect(1, eps=0.2)
    ep = got.episodes[0]
    call_steps = [t for t, (_, ready) in enumerate(spy.sent[: ep.length]) if ready.any()]
    batch = build_batch([ep], 0.9)
    with torch.no_grad():
        seq = mixed_probs(actor.sequence(batch.agent_obs, batch.agent_time), 0.2)
    for i in range(core.n_agents):
        starts = (batch.agent_time[i, 0][batch.agent_valid[i, 0]] - 1).tolist()
        for j, t in enumerate(starts):
            used = torch.from_numpy(spy.probs[call_steps.index(t)][i, 0])
            torch.testing.assert_close(used, seq[i, 0, j], atol=1e-6, rtol=0)


def test_faithful_collection_counts_every_completed_episode_and_keeps_the_last_n():
    core = ToyMacroCore(num_envs=6, max_cycles=10)
    core.reset(seed=0)
    runner = Runner(core, _actor(core), np.random.default_rng(1), 0.9, mode="faithful")
    got = runner.collect(3, eps=1.0)
    # Seeded: all six copies run to step 10 (one of them finishes a 5-step episode on the way, whose
    # successor is cut by the collection's end), so six episodes complete and 55 steps count;
    # the three kept are the last completed, all truncated at 10.
    assert (got.completed, got.counted_steps, got.executed_steps) == (6, 55, 60)
    assert [ep.length for ep in got.episodes] == [10, 10, 10] and len(got.episodes) == 3


def test_continuous_collection_loses_no_steps():
    core = ToyMacroCore(num_envs=4, max_cycles=10)
    core.reset(seed=0)
    runner = Runner(core, _actor(core), np.random.default_rng(1), 0.9, mode="continuous")
    counted = executed = 0
    for _ in range(5):
        got = runner.collect(3, eps=1.0)
        counted += got.counted_steps
        executed += got.executed_steps
        assert len(got.episodes) == got.completed
    in_flight = int(runner._t.sum())
    assert counted + in_flight == executed


def test_same_seed_same_episodes():
    def run():
        core = ToyMacroCore(num_envs=3, max_cycles=10)
        core.reset(seed=4)
        return Runner(core, _actor(core, 2), np.random.default_rng(9), 0.9).collect(5, eps=0.5).episodes

    a, b = run(), run()
    assert [e.actions.tolist() for e in a] == [e.actions.tolist() for e in b]


def test_evaluation_protocol_counts_all_episodes_finishing_on_the_last_step():
    core = ToyMacroCore(num_envs=5, max_cycles=6, goal=100)  # always truncated at step 6, all together
    core.reset(seed=0)
    res = Runner(core, _actor(core), np.random.default_rng(0), 0.9, record=False).evaluate(2)
    assert res.returns.size == 5 and np.all(res.lengths == 6)


def test_action_masks_are_respected_in_sampling():
    core = ToyMacroCore(num_envs=4, max_cycles=10, masked=True)
    core.reset(seed=0)
    got = Runner(core, _actor(core), np.random.default_rng(0), 0.9).collect(6, eps=1.0)
    acts = np.concatenate([ep.actions.reshape(-1) for ep in got.episodes])
    assert not np.any(acts == core.n_actions - 1) and got.episodes[0].action_mask is not None


class _SyncEnv(ParallelEnv):
    """A plain synchronous PettingZoo env: no macro_ready in its infos."""

    metadata = {"name": "sync_toy"}

    def __init__(self):
        self.possible_agents = ["a", "b"]
        self.max_cycles = 7
        self._t = 0

    def observation_space(self, agent):
        return spaces.Box(-1, 1, (3,), np.float32)

    def action_space(self, agent):
        return spaces.Discrete(2)

    def reset(self, seed=None, options=None):
        self.agents, self._t = list(self.possible_agents), 0
        return {a: np.zeros(3, np.float32) for a in self.agents}, {a: {} for a in self.agents}

    def step(self, actions):
        assert all(v in (0, 1) for v in actions.values()), actions  # every agent acts at every step
        self._t += 1
        obs = {a: np.full(3, self._t / 10, np.float32) for a in self.agents}
        rew = {a: float(sum(actions.values())) for a in self.agents}
        term = {a: self._t >= 5 for a in self.agents}
        trunc = {a: False for a in self.agents}
        return obs, rew, term, trunc, {a: {} for a in self.agents}


def test_pettingzoo_synchronous_env():
    core = ParallelEnvCore(_SyncEnv, num_envs=2)
    core.reset(seed=0)
    got = Runner(core, _actor(core), np.random.default_rng(0), 0.9).collect(2, eps=0.5)
    assert not core.asynchronous
    for ep in got.episodes:
        assert ep.length == 5 and ep.terminated and ep.ready.all() and np.all(ep.actions >= 0)


def test_pettingzoo_asynchronous_env_with_macro_ready():
    core = ParallelEnvCore([macmarl_envs.make("bp6") for _ in range(2)], max_cycles=100)
    core.reset(seed=0)
    got = Runner(core, _actor(core), np.random.default_rng(0), 0.98).collect(2, eps=1.0)
    assert core.asynchronous
    assert any(not ep.ready[1:-1].all() for ep in got.episodes)  # somebody was busy at some step
    with pytest.raises(ValueError, match="num_envs"):
        ParallelEnvCore(_SyncEnv)
