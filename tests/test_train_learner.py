"""The ACAC learner's mechanics on a fixed batch: critic regression, policy improvement,
zero actor gradient at eps = 1, target sync with PopArt statistics, pluggable pieces."""

import numpy as np
import pytest
import torch

from macmarl.algorithms import ActorCriticLearner
from macmarl.buffer import build_batch
from macmarl.networks import StackedActor
from macmarl.runner import Runner
from train_config_helpers import TINY, compose_config
from train_toy_env import ToyMacroCore


def _setup(overrides=()):
    torch.manual_seed(0)
    cfg = compose_config(TINY + list(overrides))
    core = ToyMacroCore(num_envs=8, max_cycles=20)
    core.reset(seed=0)
    learner = ActorCriticLearner(cfg.algo, core.n_agents, core.obs_dim, core.n_actions, 20, 0.9)
    got = Runner(core, learner.actor, np.random.default_rng(0), 0.9).collect(8, eps=1.0)
    return learner, build_batch(got.episodes, 0.9)


def test_critic_fits_its_targets_on_a_fixed_batch():
    learner, batch = _setup(["algo.c_lr=0.01", "algo.attn_dropout=0.0"])
    first = learner.update(batch, 0.5)["value_loss"]
    for _ in range(30):
        last = learner.update(batch, 0.5)["value_loss"]
    assert last < 0.5 * first


def test_policy_moves_towards_positive_advantages():
    learner, batch = _setup(["algo.a_lr=0.01", "algo.clip_ratio=0.2"])
    with torch.no_grad():
        before, _ = learner.log_probs(batch, 0.1)
    learner.critic.popart.enabled = False
    for p in learner.critic.parameters():  # a zero critic: advantages are the discounted returns
        p.data.zero_()
    learner.sync_target()
    learner.update(batch, 0.1)
    with torch.no_grad():
        after, _ = learner.log_probs(batch, 0.1)
        adv = torch.gather(batch.seg_reward[None].expand(2, -1, -1), 2, batch.agent_seg)  # proxy sign
    valid = batch.agent_valid
    good = valid & (adv > 0.5)
    assert good.any()
    assert (after - before)[good].mean() > 0


def test_uniform_exploration_gives_zero_actor_gradient():
    learner, batch = _setup()
    before = [p.detach().clone() for p in learner.actor.parameters()]
    stats = learner.update(batch, 1.0)
    assert all(torch.equal(a, b) for a, b in zip(before, learner.actor.parameters()))
    assert stats["approx_kl"] == 0.0


def test_target_sync_copies_popart_statistics():
    learner, batch = _setup()
    learner.update(batch, 0.5)
    assert learner.critic.popart.debias > 0 and learner.target_critic.popart.debias == 0
    learner.sync_target()
    assert torch.equal(learner.target_critic.popart.mu_run, learner.critic.popart.mu_run)


def test_unknown_components_are_named():
    cfg = compose_config(TINY + ["algo.critic=no_such_critic"])
    with pytest.raises(ValueError, match="algo.critic .no_such_critic."):
        ActorCriticLearner(cfg.algo, 2, 4, 3, 20, 0.9)
    cfg = compose_config(TINY + ["algo.n_minibatch=4"])
    with pytest.raises(ValueError, match="n_minibatch"):
        ActorCriticLearner(cfg.algo, 2, 4, 3, 20, 0.9)


def test_entropy_bonus_raises_policy_entropy():
    # Same seed, batch and updates; the only difference is the bonus, which pulls towards uniform.
    def entropy_after(ent_coef):
        learner, batch = _setup(["algo.a_lr=0.05", "algo.clip_ratio=0.0", f"algo.ent_coef={ent_coef}"])
        for _ in range(5):
            stats = learner.update(batch, 0.0)
        return stats["entropy"]

    assert entropy_after(1.0) > entropy_after(0.0) + 1e-3
