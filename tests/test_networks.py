"""Networks: parameter counts of spec 3.2/3.4, stacked GRU = torch GRU, step = sequence,
epsilon mixture, the agent-centric critic's own-observation rule, PopArt invariance."""

import math

import numpy as np
import pytest
import torch

from macmarl.buffer import build_batch
from macmarl.networks import (AgentCentricCritic, PopArt, SinusoidalTimeEmbedding, StackedActor, encoder_selection,
                              mixed_log_probs)
from macmarl.networks.gru_sequence import Packing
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
    out = g.unroll(x.reshape(3, 12, 4), Packing.padded(3, 2, 6)).reshape(3, 2, 6, 5)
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


def test_packed_training_logits_equal_the_padded_sequence():
    torch.manual_seed(4)
    actor = StackedActor(2, 1, 8, (8, 8), 6, 20)
    batch = build_batch([_hand_episode(), _hand_episode((1, 1)), _hand_episode((1, 0))], 0.9)
    inputs = actor.prepare(batch)
    assert inputs.packing.length.tolist() == batch.agent_valid.sum(dim=2).tolist()
    packed = actor.packed_logits(inputs)  # [N, S, A]
    seq = actor.sequence(batch.agent_obs, batch.agent_time)  # [N, E, M, A]
    for a in range(packed.shape[-1]):
        unpacked = inputs.unpacked(packed[..., a])
        torch.testing.assert_close(unpacked[batch.agent_valid], seq[..., a][batch.agent_valid], atol=1e-6, rtol=1e-5)
        assert torch.all(unpacked[~batch.agent_valid] == 0)
    assert torch.equal(inputs.unpacked(inputs.action)[batch.agent_valid], batch.agent_action[batch.agent_valid])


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
    base = critic(critic.prepare(batch), dropout=False)
    assert base.shape == batch.point_valid.shape and torch.all(base[~batch.point_valid] == 0)
    # point 2 (l=4): agent 0 is busy there; changing its held observation must not matter
    assert not batch.point_start[0, 2, 0]
    batch.point_obs[0, 2, 0] += 100.0
    torch.testing.assert_close(critic(critic.prepare(batch), dropout=False), base)
    # ... but it matters for the Duplicate ablation, whose encoders step at every joint point
    dup, batch2 = _critic_and_batch(duplicate=True, attention=attention)
    before = dup(dup.prepare(batch2), dropout=False)
    batch2.point_obs[0, 2, 0] += 100.0
    assert not torch.allclose(dup(dup.prepare(batch2), dropout=False)[0, 2:4], before[0, 2:4])


def _critic_reference(critic, batch, dropout_masks=None):
    """The agent-centric critic as plain tensor ops on the padded layout: each agent's encoder
    stepped over its own new macro-observations, the latest output gathered to every point,
    the attention block with ``attend``."""
    from macmarl.networks.attention import attend

    sel = encoder_selection(batch.point_start, batch.point_valid, critic.duplicate)  # [N, E, P]
    N, E, P = sel.shape
    H = critic.hidden
    dt = batch.point_obs.dtype
    feats = torch.zeros(N, E, P, H, dtype=dt)
    x = torch.cat([batch.point_obs, critic.time_emb(batch.point_time)[:, :, None].expand(-1, -1, N, -1)], -1)
    enc = critic.encoder
    for i in range(N):
        for e in range(E):
            h = torch.zeros(1, 1, H, dtype=dt)
            for k in range(P):
                if sel[i, e, k]:
                    xi = x[e, k, i][None, None]
                    f = torch.nn.functional.leaky_relu
                    z = f(torch.baddbmm(enc.fc2.bias[i:i + 1], f(torch.baddbmm(enc.fc1.bias[i:i + 1], xi,
                          enc.fc1.weight[i:i + 1])), enc.fc2.weight[i:i + 1]))
                    g = enc.gru
                    gi = torch.baddbmm(g.b_ih[i:i + 1], z, g.w_ih[i:i + 1])
                    h = g._cell(gi[..., : 2 * H], gi[..., 2 * H:], h, g.b_hh[i:i + 1], g.w_hh[i:i + 1])
                feats[i, e, k] = h[0, 0]
    tok = feats.permute(1, 2, 0, 3)[batch.point_valid]
    A = critic.attention
    R, n, d = tok.shape
    m_emb, m_probs, m_attn, m_mlp = (m if m is None or m.dim() == 4 else m.view(R, n, d)
                                     for m in (dropout_masks or (None,) * 4))
    y = tok + A.pos.weight[:n]
    y = y * m_emb if m_emb is not None else y
    q, k, v = (t.reshape(R, n, A.n_heads, d // A.n_heads).transpose(1, 2) for t in A.qkv(A.ln1(y)).split(d, -1))
    a = A.attn_proj(attend(q, k, v, m_probs).transpose(1, 2).reshape(R, n, d))
    y = y + (a * m_attn if m_attn is not None else a)
    m = A.mlp_proj(torch.nn.functional.gelu(A.fc(A.ln2(y)), approximate="tanh"))
    y = A.ln_f(y + (m * m_mlp if m_mlp is not None else m))
    values = torch.zeros(E, P, dtype=dt)
    values[batch.point_valid] = critic.popart(y.mean(dim=1))
    return values


@pytest.mark.parametrize("duplicate", [False, True])
def test_critic_equals_its_tensor_op_statement(duplicate, monkeypatch):
    """Packing, kernels (GRU, attention core, GELU) and the one dropout draw per pass equal the
    step-by-step tensor-op critic to float rounding: outputs and every parameter gradient."""
    import macmarl.networks.attention as att

    critic, batch = _critic_and_batch(duplicate=duplicate)
    critic.double()
    batch.point_obs = batch.point_obs.double()
    critic.time_emb.table = critic.time_emb.table.double()
    drawn = []

    def recording(p, shapes, device):
        masks = [m.double() for m in real(p, shapes, device)]
        drawn.append(masks)
        return masks

    real = att.dropout_masks
    monkeypatch.setattr(att, "dropout_masks", recording)
    for dropout in (False, True):
        ours = critic(critic.prepare(batch), dropout=dropout)
        g_ours = torch.autograd.grad(ours.square().sum(), list(critic.parameters()), allow_unused=True)
        ref = _critic_reference(critic, batch, drawn[-1] if dropout else None)
        g_ref = torch.autograd.grad(ref.square().sum(), list(critic.parameters()), allow_unused=True)
        torch.testing.assert_close(ours, ref, atol=1e-12, rtol=1e-10)
        for a, b in zip(g_ours, g_ref):
            if a is None or b is None:
                assert a is None and b is None
            else:
                torch.testing.assert_close(a, b, atol=1e-11, rtol=1e-9)
    assert len(drawn) == 1  # one draw per pass with dropout, none without


def test_dropout_switch():
    critic, batch = _critic_and_batch()
    inputs = critic.prepare(batch)
    torch.testing.assert_close(critic(inputs, dropout=False), critic(inputs, dropout=False))
    assert not torch.allclose(critic(inputs, dropout=True), critic(inputs, dropout=True))
    torch.manual_seed(7)
    a = critic(inputs, dropout=True)
    torch.manual_seed(7)
    assert torch.equal(critic(inputs, dropout=True), a)  # the masks follow torch's generator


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
    ours = attend(q, k, v, None)
    ref = torch.nn.functional.scaled_dot_product_attention(q, k, v)
    torch.testing.assert_close(ours, ref, atol=1e-6, rtol=1e-5)
    g_ours = torch.autograd.grad(ours.square().sum(), (q, k, v))
    g_ref = torch.autograd.grad(ref.square().sum(), (q, k, v))
    for a, b in zip(g_ours, g_ref):
        torch.testing.assert_close(a, b, atol=1e-5, rtol=1e-4)


@pytest.mark.parametrize("n_tokens, masked", [(1, False), (3, True), (6, True), (12, False)])
def test_attention_core_kernel_equals_attend(n_tokens, masked):
    from macmarl.networks.attention import AttentionCore, attend, dropout_masks

    torch.manual_seed(n_tokens)
    R, d, heads = 7, 8, 2
    qkv = torch.randn(R, n_tokens, 3 * d, dtype=torch.float64, requires_grad=True)
    mask = dropout_masks(0.3, [(R, heads, n_tokens, n_tokens)], torch.device("cpu"))[0].double() if masked else None
    ours = AttentionCore.apply(qkv.view(R * n_tokens, 3 * d), mask, heads, n_tokens).view(R, n_tokens, d)
    q, k, v = (t.reshape(R, n_tokens, heads, d // heads).transpose(1, 2) for t in qkv.split(d, dim=-1))
    ref = attend(q, k, v, mask).transpose(1, 2).reshape(R, n_tokens, d)
    torch.testing.assert_close(ours, ref, atol=1e-13, rtol=1e-12)
    w = torch.randn_like(ref)
    (g_ours,) = torch.autograd.grad((ours * w).sum(), qkv)
    (g_ref,) = torch.autograd.grad((ref * w).sum(), qkv)
    torch.testing.assert_close(g_ours, g_ref, atol=1e-13, rtol=1e-12)
    assert torch.autograd.gradcheck(lambda x: AttentionCore.apply(x.view(R * n_tokens, -1), mask, heads, n_tokens),
                                    (qkv,))


def test_gelu_kernel_equals_torch_tanh_gelu():
    from macmarl.networks.attention import GeluTanh

    torch.manual_seed(0)
    x = (torch.randn(3000, dtype=torch.float64) * 4).requires_grad_()
    ours, ref = GeluTanh.apply(x), torch.nn.functional.gelu(x, approximate="tanh")
    torch.testing.assert_close(ours, ref, atol=1e-14, rtol=1e-13)
    torch.testing.assert_close(torch.autograd.grad(ours.sum(), x)[0], torch.autograd.grad(ref.sum(), x)[0],
                               atol=1e-13, rtol=1e-12)
    x32 = x.detach().float()
    torch.testing.assert_close(GeluTanh.forward(None, x32), torch.nn.functional.gelu(x32, approximate="tanh"),
                               atol=1e-6, rtol=1e-6)  # float32: a few ulp (exp within 2 ulp)


def test_dropout_masks_drop_at_the_rate_and_follow_torch_seed():
    from macmarl.networks.attention import dropout_masks

    torch.manual_seed(0)
    a, b = dropout_masks(0.1, [(400, 500), (7,)], torch.device("cpu"))
    assert a.shape == (400, 500) and b.shape == (7,)
    kept = a[a != 0]
    assert torch.all(kept == torch.tensor(1 / 0.9, dtype=torch.float32))
    n = a.numel()
    assert abs(float((a == 0).float().mean()) - 0.1) < 4 * math.sqrt(0.1 * 0.9 / n)  # 4 sigma
    # neighbouring entries are independent (no lattice structure in the counter-based stream)
    pair = ((a.view(-1)[:-1] == 0) & (a.view(-1)[1:] == 0)).float().mean()
    assert abs(float(pair) - 0.01) < 4 * math.sqrt(0.01 * 0.99 / n)
    torch.manual_seed(0)
    a2, _ = dropout_masks(0.1, [(400, 500), (7,)], torch.device("cpu"))
    assert torch.equal(a, a2)
    assert not torch.equal(dropout_masks(0.1, [(400, 500)], torch.device("cpu"))[0], a)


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
