"""Networks: parameter counts of spec 3.2/3.4, stacked GRU = torch GRU, step = sequence,
epsilon mixture, the agent-centric critic's own-observation rule, PopArt invariance."""

import math

import numpy as np
import pytest
import torch

from macmarl.buffer import build_batch
from macmarl.networks import AgentCentricCritic, PopArt, SinusoidalTimeEmbedding, StackedActor, mixed_log_probs
from macmarl.networks.stacked import StackedGRU
from test_buffer import _hand_episode


def n_params(m):
    return sum(p.numel() for p in m.parameters())


@pytest.mark.parametrize("n, obs, act, mlp, rnn, per_actor", [
    (2, 5, 8, (32, 32), 32, 9032), (3, 32, 14, (32, 32), 32, 10094), (6, 48, 21, (128, 64), 64, 65941)])
def test_actor_parameter_counts(n, obs, act, mlp, rnn, per_actor):
    assert n_params(StackedActor(n, obs, act, mlp, rnn, 100)) == n * per_actor


@pytest.mark.parametrize("n, obs, mlp, rnn, attn, spec", [
    (2, 5, (32, 32), 32, True, 60897), (3, 32, (128, 64), 64, True, 290497), (6, 48, (128, 64), 64, True, 477505),
    (2, 5, (32, 32), 32, False, 17409), (3, 32, (128, 64), 64, False, 187137), (6, 48, (128, 64), 64, False, 386433)])
def test_critic_parameter_counts(n, obs, mlp, rnn, attn, spec):
    count = n_params(AgentCentricCritic(n, obs, mlp, rnn, 100, use_attention=attn))
    unused_token_table = rnn if attn else 0  # the reference's vocabulary-1 token embedding is never read
    assert count == spec - unused_token_table


def test_time_embedding_is_sin_cos_of_one_based_index():
    emb = SinusoidalTimeEmbedding(100, 2)
    assert emb.table.shape == (105, 2)
    np.testing.assert_allclose(emb(torch.tensor([3])).numpy(), [[math.sin(3), math.cos(3)]], rtol=1e-6)
    wide = SinusoidalTimeEmbedding(10, 4)(torch.tensor([2]))[0]
    np.testing.assert_allclose(wide.numpy(), [math.sin(2), math.cos(2), math.sin(0.02), math.cos(0.02)], rtol=1e-5)
    assert not any(True for _ in emb.parameters())
    with pytest.raises(ValueError, match="exceeds"):
        emb(torch.tensor([200]))


def test_stacked_gru_equals_torch_gru_per_agent():
    torch.manual_seed(0)
    g = StackedGRU(3, 4, 5)
    x = torch.randn(3, 2, 6, 4)
    out = g.unroll(x)
    for i in range(3):
        ref = torch.nn.GRU(4, 5, batch_first=True)
        with torch.no_grad():
            ref.weight_ih_l0.copy_(g.w_ih[i].T)
            ref.weight_hh_l0.copy_(g.w_hh[i].T)
            ref.bias_ih_l0.copy_(g.b_ih[i, 0])
            ref.bias_hh_l0.copy_(g.b_hh[i, 0])
        torch.testing.assert_close(out[i], ref(x[i])[0], atol=1e-6, rtol=1e-5)


def test_actor_step_by_step_equals_sequence():
    torch.manual_seed(1)
    actor = StackedActor(2, 3, 4, (8, 8), 6, 50)
    obs, time = torch.randn(2, 5, 7, 3), torch.randint(1, 40, (2, 5, 7))
    seq = actor.sequence(obs, time)
    h = actor.initial_state(5)
    for t in range(7):
        logits, h = actor.step(obs[:, :, t], time[:, :, t], h)
        torch.testing.assert_close(logits, seq[:, :, t], atol=1e-5, rtol=1e-5)


def test_epsilon_mixture_and_masks():
    z = torch.tensor([[2.0, 0.0, -1.0, 0.5]], requires_grad=True)
    p = mixed_log_probs(z, 0.3).exp()
    torch.testing.assert_close(p, 0.7 * torch.softmax(z, -1) + 0.075)
    uni = mixed_log_probs(z, 1.0)
    torch.testing.assert_close(uni.exp(), torch.full((1, 4), 0.25))
    uni[0, 0].backward()
    assert torch.all(z.grad == 0)
    mask = torch.tensor([[True, False, True, True]])
    pm = mixed_log_probs(z, 0.3, mask).exp()
    assert pm[0, 1].item() == 0.0 and pm.sum().item() == pytest.approx(1.0)
    z2 = z.detach().clone().requires_grad_(True)
    mixed_log_probs(z2, 0.3, mask)[0, 2].backward()
    assert torch.isfinite(z2.grad).all()
    with pytest.raises(ValueError, match="eps"):
        mixed_log_probs(z, 1.5)


def _critic_and_batch(duplicate=False, attention=True):
    torch.manual_seed(2)
    critic = AgentCentricCritic(2, 1, (8, 8), 8, 20, use_attention=attention, duplicate=duplicate)
    return critic, build_batch([_hand_episode(), _hand_episode((1, 1))], 0.9)


@pytest.mark.parametrize("attention", [True, False])
def test_encoders_read_only_their_own_new_macro_observations(attention):
    critic, batch = _critic_and_batch(attention=attention)
    index = critic.prepare(batch)
    base = critic(batch, index, dropout=False)
    assert base.shape == batch.point_valid.shape and torch.all(base[~batch.point_valid] == 0)
    # point 2 (l=4): agent 0 is busy there; changing its held observation must not matter
    assert not batch.point_start[0, 2, 0]
    batch.point_obs[0, 2, 0] += 100.0
    torch.testing.assert_close(critic(batch, index, dropout=False), base)
    # ... but it matters for the Duplicate ablation, whose encoders step at every joint point
    dup, batch2 = _critic_and_batch(duplicate=True, attention=attention)
    dup_index = dup.prepare(batch2)
    before = dup(batch2, dup_index, dropout=False)
    batch2.point_obs[0, 2, 0] += 100.0
    assert not torch.allclose(dup(batch2, dup_index, dropout=False)[0, 2:4], before[0, 2:4])


def test_dropout_switch():
    critic, batch = _critic_and_batch()
    index = critic.prepare(batch)
    torch.testing.assert_close(critic(batch, index, dropout=False), critic(batch, index, dropout=False))
    assert not torch.allclose(critic(batch, index, dropout=True), critic(batch, index, dropout=True))


def test_popart_update_keeps_unnormalised_outputs():
    torch.manual_seed(3)
    pop = PopArt(4)
    x = torch.randn(10, 4)
    before = pop.denormalize(pop(x))
    pop.update(torch.randn(50) * 30 + 100)
    mu, sigma = pop.stats()
    assert mu.item() == pytest.approx(100, rel=0.2) and sigma.item() > 10
    torch.testing.assert_close(pop.denormalize(pop(x)), before, atol=1e-3, rtol=1e-4)
    torch.testing.assert_close(pop.denormalize(pop.normalize(torch.tensor([5.0]))), torch.tensor([5.0]))


@pytest.mark.parametrize("n_tokens", [1, 3, 6, 12])
def test_attend_equals_scaled_dot_product_attention(n_tokens):
    from macmarl.networks.attention import attend

    torch.manual_seed(n_tokens)
    q, k, v = (torch.randn(5, 2, n_tokens, 4, requires_grad=True) for _ in range(3))
    ours = attend(q, k, v, 0.0)
    ref = torch.nn.functional.scaled_dot_product_attention(q, k, v)
    torch.testing.assert_close(ours, ref, atol=1e-6, rtol=1e-5)
    g_ours = torch.autograd.grad(ours.square().sum(), (q, k, v))
    g_ref = torch.autograd.grad(ref.square().sum(), (q, k, v))
    for a, b in zip(g_ours, g_ref):
        torch.testing.assert_close(a, b, atol=1e-5, rtol=1e-4)


def test_attend_dropout_zeroes_attention_weights():
    from macmarl.networks.attention import attend

    torch.manual_seed(0)
    q, k = torch.randn(2000, 1, 3, 4), torch.randn(2000, 1, 3, 4)
    v = torch.eye(3).expand(2000, 1, 3, 3)  # the output row is the (dropped, rescaled) weight row
    w = attend(q, k, v, 0.5)
    assert 0.4 < float((w == 0).float().mean()) < 0.6
    kept = w[w > 0]
    full = torch.softmax((q @ k.transpose(-1, -2)) / 2.0, -1)
    torch.testing.assert_close(kept, (2 * full)[w > 0])


@pytest.mark.parametrize("time_emb,layer_norm", [(True, True), (False, False)])
def test_collection_step_is_bitwise_the_module_step(time_emb, layer_norm):
    torch.manual_seed(2)
    actor = StackedActor(3, 4, 5, (8, 8), 6, 50, time_emb=time_emb, layer_norm=layer_norm)
    obs, time, h = torch.randn(3, 7, 4), torch.randint(1, 50, (3, 7)), torch.randn(3, 7, 6)
    logits_mod, h_mod = actor.step(obs, time, h)  # gradients on: parameter views
    with torch.no_grad():
        logits_fast, h_fast = actor.step(obs, time, h)  # collection: cached detached aliases
        actor.out.weight.add_(1.0)  # an in-place update (optimiser, load_state_dict) is seen at once
        moved, _ = actor.step(obs, time, h)
    assert torch.equal(logits_fast, logits_mod) and torch.equal(h_fast, h_mod)
    assert not torch.equal(moved, logits_fast)
