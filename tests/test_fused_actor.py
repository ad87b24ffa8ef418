"""The fused collection step equals StackedActor.step + the epsilon mixture + numpy inverse-CDF
sampling: probabilities and hidden states to 1e-6, actions exactly on the seeded cases here;
its parameter views follow in-place updates and replaced storage."""

import numpy as np
import pytest
import torch

import macmarl_envs
from macmarl.networks.actor import StackedActor, mixed_probs
from macmarl.networks.fused_actor import FusedActorStep
from macmarl.runner import Runner

# (env, actor MLP, GRU): the paper's sizes of each family
FAMILIES = [("bp10", (32, 32), 32), ("ovcA7", (32, 32), 32), ("ovcA11_N6", (128, 64), 64)]


def _perturbed_actor(n, d, a, mlp, rnn, max_len, seed, **kw):
    torch.manual_seed(seed)
    actor = StackedActor(n, d, a, mlp, rnn, max_len, **kw)
    with torch.no_grad():  # non-zero biases, non-unit LayerNorm gains: every parameter matters
        for p in actor.parameters():
            p.add_(0.05 * torch.randn_like(p))
    return actor


def _torch_reference(actor, obs, time, ready, mask, h, u, eps):
    """What the runner computed before the fused step: torch step, mixture, numpy cumsum draw."""
    with torch.no_grad():
        logits, h_new = actor.step(torch.from_numpy(obs).transpose(0, 1),
                                   torch.from_numpy(time)[None].expand(actor.n_agents, -1), torch.from_numpy(h))
        m = None if mask is None else torch.from_numpy(mask.transpose(1, 0, 2) > 0)
        probs = mixed_probs(logits, eps, m).numpy()
    cdf = np.cumsum(probs, axis=-1)
    actions = np.minimum((cdf < (u * cdf[..., -1])[..., None]).sum(-1), actor.n_actions - 1).T
    h_ref = np.where(ready.T[..., None], h_new.numpy(), h)
    return probs, h_ref, np.where(ready, actions, -1)


def _inputs(core, rng, steps):
    """Real observations of ``core`` after ``steps`` random micro-steps, random times and hidden states."""
    obs, ready = core.reset(seed=int(rng.integers(1000)))
    for _ in range(steps):
        res = core.step(np.where(ready, rng.integers(0, core.n_actions, ready.shape), -1))
        obs, ready = res.obs, res.ready
    ready = rng.random(ready.shape) < 0.6
    ready[0] = True
    time = rng.integers(1, core.max_cycles + 1, core.num_envs)
    return obs, time, ready


@pytest.mark.parametrize("env,mlp,rnn", FAMILIES)
@pytest.mark.parametrize("time_emb,layer_norm", [(True, True), (False, False), (True, False)])
@pytest.mark.parametrize("masked", [False, True])
@pytest.mark.parametrize("eps", [0.0, 0.3, 1.0])
def test_fused_step_matches_the_torch_step(env, mlp, rnn, time_emb, layer_norm, masked, eps):
    core = macmarl_envs.make_vec(env, num_envs=8)
    rng = np.random.default_rng(7)
    N, A = core.n_agents, core.n_actions
    actor = _perturbed_actor(N, core.obs_dim, A, mlp, rnn, core.max_cycles, 3, time_emb=time_emb,
                             layer_norm=layer_norm)
    obs, time, ready = _inputs(core, rng, 5)
    h = rng.standard_normal((N, core.num_envs, rnn)).astype(np.float32)
    mask = None
    if masked:  # some agents with a single available action, one row fully masked (a busy agent's)
        mask = (rng.random((core.num_envs, N, A)) < 0.5).astype(np.int8)
        mask[:, :, 1] = 1
        mask[1, 0] = 0
        mask[1, 0, 3] = 1
        ready[1, 0] = True
        mask[2, 0] = 0
        ready[2, 0] = False
    u = rng.random((N, core.num_envs))
    probs, h_ref, actions_ref = _torch_reference(actor, obs, time, ready, mask, h, u, eps)
    fused = FusedActorStep(actor)
    h_fused = h.copy()
    actions = fused.step(obs, time, ready, mask, h_fused, u, eps)
    on = ready.T
    np.testing.assert_allclose(fused.probs[on], probs[on], atol=1e-6, rtol=0)
    np.testing.assert_allclose(h_fused, h_ref, atol=1e-6, rtol=0)
    np.testing.assert_array_equal(h_fused[~on], h[~on])  # busy agents keep their state bit for bit
    np.testing.assert_array_equal(actions, actions_ref)
    assert np.all(actions[~ready] == -1)
    if masked:
        assert np.all(fused.probs[on][mask.transpose(1, 0, 2)[on] == 0] == 0.0)
        assert actions[1, 0] == 3  # the only available action


def test_actions_are_the_numpy_inverse_cdf_of_the_fused_probabilities():
    rng = np.random.default_rng(0)
    actor = _perturbed_actor(3, 6, 9, (16, 16), 8, 50, 1)
    fused = FusedActorStep(actor)
    for _ in range(20):
        obs = rng.standard_normal((16, 3, 6)).astype(np.float32)
        ready = rng.random((16, 3)) < 0.7
        u = rng.random((3, 16))
        actions = fused.step(obs, rng.integers(1, 50, 16), ready, None, np.zeros((3, 16, 8), np.float32), u, 0.2)
        cdf = np.cumsum(fused.probs, axis=-1)
        expected = np.minimum((cdf < (u * cdf[..., -1])[..., None]).sum(-1), 8).T
        np.testing.assert_array_equal(actions[ready], expected[ready])


def test_parameter_views_follow_in_place_updates_and_a_replaced_storage():
    rng = np.random.default_rng(1)
    actor = _perturbed_actor(2, 4, 5, (8, 8), 6, 30, 2)
    fused = FusedActorStep(actor)
    obs, time = rng.standard_normal((3, 2, 4)).astype(np.float32), np.array([1, 4, 9])
    ready, u = np.ones((3, 2), bool), rng.random((2, 3))

    def probs():
        fused.step(obs, time, ready, None, np.zeros((2, 3, 6), np.float32), u, 0.1)
        return fused.probs.copy()

    def reference():
        return _torch_reference(actor, obs, time, ready, None, np.zeros((2, 3, 6), np.float32), u, 0.1)[0]

    before = probs()
    with torch.no_grad():
        actor.out.bias.add_(torch.arange(5.0))  # an optimiser step: in place, no refresh needed
    np.testing.assert_allclose(probs(), reference(), atol=1e-6, rtol=0)
    assert not np.allclose(probs(), before)
    state = {k: v.clone() for k, v in actor.state_dict().items()}
    state["encoder.fc1.weight"].mul_(-1.0)
    actor.load_state_dict(state)  # copies in place
    np.testing.assert_allclose(probs(), reference(), atol=1e-6, rtol=0)
    with torch.no_grad():
        actor.encoder.gru.w_hh.data = actor.encoder.gru.w_hh.data * 3.0  # a new storage (e.g. copied from a GPU)
        actor.encoder.fc2.weight.data = actor.encoder.fc2.weight.data.flip(-1).clone()
    fused.refresh()
    np.testing.assert_allclose(probs(), reference(), atol=1e-6, rtol=0)


def test_bad_parameters_and_time_indices_are_rejected():
    actor = StackedActor(2, 4, 5, (8, 8), 6, 10)
    fused = FusedActorStep(actor)
    args = (np.zeros((1, 2, 4), np.float32), np.array([16]), np.ones((1, 2), bool), None,
            np.zeros((2, 1, 6), np.float32), np.zeros((2, 1)))
    with pytest.raises(ValueError, match="time index 16 exceeds"):  # the table has max_len + 5 = 15 rows
        fused.step(*args, 0.0)
    with pytest.raises(ValueError, match="eps must lie in"):
        fused.step(*args, 1.5)
    actor.double()
    with pytest.raises(ValueError, match="float32 CPU parameters"):
        fused.refresh()


@pytest.mark.parametrize("env", ["bp6", "ovcA7"])
def test_runner_trajectories_equal_the_torch_path(env):
    """Every fused call of a real collection: same actions and hidden states as the torch path."""
    core = macmarl_envs.make_vec(env, num_envs=4)
    core.reset(seed=11)
    actor = _perturbed_actor(core.n_agents, core.obs_dim, core.n_actions, (32, 32), 32, core.max_cycles, 5)
    runner = Runner(core, actor, np.random.default_rng(4), 0.99)
    fused, checked = runner._fused, []
    step = fused.step

    def compare(obs, time, ready, mask, h, u, eps):
        probs, h_ref, actions_ref = _torch_reference(actor, obs, time, ready, mask, h.copy(), u, eps)
        actions = step(obs, time, ready, mask, h, u, eps)
        np.testing.assert_array_equal(actions, actions_ref)
        np.testing.assert_allclose(h, h_ref, atol=1e-6, rtol=0)
        checked.append(int(ready.sum()))
        return actions

    fused.step = compare
    runner.collect(8, eps=0.3)
    assert sum(checked) > 300  # ready agents whose action was compared


@pytest.mark.parametrize("eps", [0.0, 0.3, 1.0])
def test_a_ready_agent_without_available_actions_draws_uniformly(eps):
    """The no-available-action branch: its probabilities are uniform and sum to 1 at every eps, so the
    draw stays defined, as the torch reference (``mixed_probs``) gives them; other rows are unaffected."""
    rng = np.random.default_rng(3)
    N, B, A, D, H = 2, 64, 5, 4, 6
    actor = _perturbed_actor(N, D, A, (8, 8), H, 30, 4)
    obs = rng.standard_normal((B, N, D)).astype(np.float32)
    time, ready = rng.integers(1, 30, B), np.ones((B, N), bool)
    mask = (rng.random((B, N, A)) < 0.6).astype(np.int8)
    mask[:, :, 0] = 1
    mask[:, 0] = 0  # agent 0 has nothing available in every copy
    u = rng.random((N, B))
    h = np.zeros((N, B, H), np.float32)
    fused = FusedActorStep(actor)
    actions = fused.step(obs, time, ready, mask, h, u, eps)
    empty = fused.probs[0]
    np.testing.assert_allclose(empty.sum(-1), 1.0, rtol=1e-6)
    np.testing.assert_array_equal(empty, np.full((B, A), np.float32(1.0) / A))
    assert np.all((actions[:, 0] >= 0) & (actions[:, 0] < A)) and len(set(actions[:, 0].tolist())) == A
    np.testing.assert_allclose(fused.probs[1].sum(-1), 1.0, rtol=1e-6)
    probs, _, actions_ref = _torch_reference(actor, obs, time, ready, mask, np.zeros((N, B, H), np.float32), u, eps)
    np.testing.assert_allclose(fused.probs, probs, atol=1e-6, rtol=0)
    np.testing.assert_array_equal(actions, actions_ref)


def test_the_draw_comparison_script_compares_every_ready_draw(capsys):
    """``benchmarks/fused_actor.py`` (behind the docs' count of differing draws) on a short bp6 collection."""
    import importlib.util
    import json
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "benchmarks" / "fused_actor.py"
    spec = importlib.util.spec_from_file_location("fused_actor_bench", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert mod.main(["--env", "bp6", "--draws", "300", "--perturb", "0.1", "--json"]) == 0
    (row,) = json.loads(capsys.readouterr().out)
    assert row["env"] == "bp6" and row["draws"] >= 300 and row["differed"] == 0
    assert 0 < row["max_prob_gap"] < 1e-6
