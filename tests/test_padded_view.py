"""The padded view of the shared buffer equals each agent's held observation at every joint decision point.

The expected values come from a manual step-by-step replay through the PettingZoo env: each
agent remembers the observation it received when it last became ready; at every step where
some agent is ready (and at the step after the last one when an agent finished there), the
joint padded observation is every agent's remembered observation.
"""

import numpy as np
import pytest
import torch

import macmarl_envs
from macmarl.buffer import RolloutBuffer, build_batch
from macmarl.networks.actor import StackedActor
from macmarl.networks.padded_critic import PaddedJointCritic
from macmarl.runner import Runner

ENVS = ["bp6", "ovcA7", "bp6_micro"]  # an unregistered one fails in make(), as it should
MAX_LEN = 40


def _replay(name: str, seed: int):
    """Play one episode with random actions; returns the buffer's episode and the manual expectations."""
    env = macmarl_envs.make(name, max_cycles=MAX_LEN)
    rng = np.random.default_rng(seed)
    obs, infos = env.reset(seed=seed)
    agents = list(env.possible_agents)
    N, D = len(agents), env.core.obs_dim
    buf = RolloutBuffer(1, N, D, MAX_LEN)

    def arrays(obs, infos):
        return (np.stack([obs[a] for a in agents])[None].astype(np.float32),
                np.array([[infos[a]["macro_ready"] for a in agents]]))

    o, ready = arrays(obs, infos)
    buf.start(o, ready)
    held = o[0].copy()
    exp_obs, exp_start, exp_time = [held.copy()], [ready[0].copy()], [1]
    t, done = 0, False
    while not done:
        acts = {a: int(rng.integers(env.action_space(a).n)) for i, a in enumerate(agents) if ready[0, i]}
        sent = np.array([[acts.get(a, -1) for a in agents]])
        obs, rewards, terms, truncs, infos = env.step(acts)
        o, ready = arrays(obs, infos)
        t += 1
        done = all(terms.values()) or all(truncs.values())
        reward = np.array([np.mean([rewards[a] for a in agents])])
        buf.add(sent, reward, o, ready, np.array([all(terms.values())]), np.array([all(truncs.values())]), o, ready)
        held = np.where(ready[0][:, None], o[0], held)  # only ready agents receive a new observation
        if ready[0].any():
            exp_obs.append(held.copy())
            exp_start.append(ready[0].copy())
            exp_time.append(t + 1)
    (episode,) = buf.pop_completed()
    return episode, np.stack(exp_obs), np.stack(exp_start), np.array(exp_time)


@pytest.mark.parametrize("name", ENVS)
@pytest.mark.parametrize("seed", [0, 3])
def test_padded_view_equals_manual_held_observations(name, seed):
    episode, exp_obs, exp_start, exp_time = _replay(name, seed)
    batch = build_batch([episode], gamma=0.98)
    P = int(batch.point_valid[0].sum())
    assert P == len(exp_obs) and P >= 2
    np.testing.assert_array_equal(batch.point_obs[0, :P].numpy(), exp_obs)
    np.testing.assert_array_equal(batch.point_start[0, :P].numpy(), exp_start)
    np.testing.assert_array_equal(batch.point_time[0, :P].numpy(), exp_time)
    if name.endswith("_micro"):
        assert exp_start.all(), "every agent is ready at every step of a micro env"


def test_padded_view_of_runner_episodes_holds_observations_between_starts():
    """Episodes from the trainer's runner: at every point, each agent's entry is its last start's observation."""
    core = macmarl_envs.make_vec("bp6", num_envs=3, max_cycles=MAX_LEN)
    core.reset(seed=5)
    actor = StackedActor(core.n_agents, core.obs_dim, core.n_actions, (8, 8), 8, MAX_LEN)
    episodes = Runner(core, actor, np.random.default_rng(5), 0.98).collect(4, 1.0).episodes
    batch = build_batch(episodes, 0.98)
    for e, ep in enumerate(episodes):
        P = int(batch.point_valid[e].sum())
        steps = batch.point_time[e, :P].numpy() - 1
        for i in range(core.n_agents):
            own_starts = np.flatnonzero(ep.ready[:, i])
            latest = own_starts[np.searchsorted(own_starts, steps, side="right") - 1]
            np.testing.assert_array_equal(batch.point_obs[e, :P, i].numpy(), ep.obs[latest, i])
        assert not batch.point_obs[e, P:].any(), "padding points must be zero"


def test_padded_critic_reads_the_padded_view_only():
    """Values are 0 on padding; changing a held observation at point k moves values from k on, not before."""
    episode, *_ = _replay("bp6", 1)
    batch = build_batch([episode, _replay("bp6", 2)[0]], 0.98)
    critic = PaddedJointCritic(2, 2, batch.point_obs.shape[-1], (8, 8), 8)
    values = critic(critic.prepare(batch))
    assert values.shape == (2, *batch.point_valid.shape)
    assert torch.all(values[:, ~batch.point_valid] == 0)
    changed = batch.point_obs.clone()
    changed[0, 1, 0] += 1.0
    changed_batch = type(batch)(**{**batch.__dict__, "point_obs": changed})
    moved = critic(critic.prepare(changed_batch))
    assert torch.equal(moved[:, 0, :1], values[:, 0, :1]) and not torch.equal(moved[:, 0, 1:2], values[:, 0, 1:2])
