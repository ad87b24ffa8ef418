"""``algo.entropy_of``: the entropy bonus on the eps-mixed behaviour policy (the default) or on the
actor's own softmax (``acac_softmax_ent``, issue 26)."""

import pytest
import torch

from test_train_learner import _setup


def test_softmax_entropy_is_the_entropy_at_eps_zero():
    mixture, batch = _setup()
    softmax, _ = _setup(["algo.entropy_of=softmax"])  # same seed: same weights
    inputs = mixture.prepare(batch)[2]
    with torch.no_grad():
        logp_mix, ent_mix = mixture.log_probs(inputs, 0.6)
        logp_soft, ent_soft = softmax.log_probs(inputs, 0.6)
        _, ent_eps0 = mixture.log_probs(inputs, 0.0)
    assert torch.equal(logp_mix, logp_soft)  # the PPO ratio is unchanged: only the entropy differs
    assert torch.equal(ent_soft, ent_eps0)
    assert not torch.allclose(ent_mix, ent_soft)


def test_only_a_softmax_bonus_moves_the_actor_at_uniform_exploration():
    # At eps = 1 the mixture is uniform whatever the softmax: neither the surrogate nor a bonus on
    # the mixture has a gradient, while a bonus on the softmax still spreads it.
    def after(entropy_of):
        learner, batch = _setup(["algo.a_lr=0.05", "algo.ent_coef=1.0", f"algo.entropy_of={entropy_of}"])
        inputs = learner.prepare(batch)[2]
        before = [p.detach().clone() for p in learner.actor.parameters()]
        with torch.no_grad():
            start = learner.log_probs(inputs, 0.0)[1][batch.agent_valid].mean()
        for _ in range(5):
            learner.update(batch, 1.0)
        with torch.no_grad():
            end = learner.log_probs(inputs, 0.0)[1][batch.agent_valid].mean()
        moved = any(not torch.equal(a, b) for a, b in zip(before, learner.actor.parameters()))
        return moved, float(end - start)

    assert after("mixture") == (False, 0.0)
    moved, gain = after("softmax")
    assert moved and gain > 0


def test_unknown_entropy_of_is_refused_by_name():
    with pytest.raises(ValueError, match="algo.entropy_of='behaviour'"):
        _setup(["algo.entropy_of=behaviour"])
