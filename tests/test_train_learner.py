"""The ACAC learner's mechanics on a fixed batch: critic regression, policy improvement,
zero actor gradient at eps = 1, target sync with PopArt statistics, pluggable pieces,
train.precision / train.device and checkpoints moved between devices."""

import numpy as np
import pytest
import torch

from macmarl.algorithms import ActorCriticLearner
from macmarl.buffer import build_batch
from macmarl.runner import Runner
from train_config_helpers import TINY, compose_config
from train_toy_env import ToyMacroCore


def _setup(overrides=(), precision="fp32"):
    torch.manual_seed(0)
    cfg = compose_config(TINY + list(overrides))
    core = ToyMacroCore(num_envs=8, max_cycles=20)
    core.reset(seed=0)
    learner = ActorCriticLearner(cfg.algo, core.n_agents, core.obs_dim, core.n_actions, 20, 0.9, precision=precision)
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
    actor_in = learner.prepare(batch)[2]
    with torch.no_grad():
        before, _ = learner.log_probs(actor_in, 0.1)
    learner.critic.popart.enabled = False
    for p in learner.critic.parameters():  # a zero critic: advantages are the discounted returns
        p.data.zero_()
    learner.sync_target()
    learner.update(batch, 0.1)
    with torch.no_grad():
        after, _ = learner.log_probs(actor_in, 0.1)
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


def test_update_reports_only_the_logged_losses():
    learner, batch = _setup()
    assert set(learner.update(batch, 0.5)) == {"value_loss", "policy_loss", "entropy", "approx_kl", "clipfrac"}


def _target_equals_online(learner, batch):
    inputs = learner.critic.prepare(batch)
    with torch.no_grad():
        return torch.equal(learner.target_critic(inputs, dropout=False), learner.critic(inputs, dropout=False))


def test_target_critic_outputs_equal_the_online_critic_after_sync_and_load():
    # The stacked layers cache detached aliases of their parameters for no-grad passes
    # (networks/stacked.py): a sync or a load must be seen through them.
    learner, batch = _setup()
    assert _target_equals_online(learner, batch)  # a deep copy at construction
    learner.update(batch, 0.5)
    assert not _target_equals_online(learner, batch)  # the online critic moved, the target did not
    learner.sync_target()
    assert _target_equals_online(learner, batch)
    state = {k: v for k, v in learner.state_dict().items()}
    other, _ = _setup(["seed=1"])
    other.update(batch, 0.5)  # fill its alias caches with its own (different) parameters
    other.load_state_dict(state)
    assert _target_equals_online(other, batch)
    inputs = other.critic.prepare(batch)
    with torch.no_grad():
        assert torch.equal(other.critic(inputs, dropout=False), learner.critic(inputs, dropout=False))


def test_precision_and_device_are_checked_at_construction(monkeypatch):
    cfg = compose_config(TINY)
    with pytest.raises(ValueError, match="train.precision must be one of"):
        ActorCriticLearner(cfg.algo, 2, 4, 3, 20, 0.9, precision="fp16")
    with pytest.raises(ValueError, match="train.device must be one of"):
        ActorCriticLearner(cfg.algo, 2, 4, 3, 20, 0.9, device="tpu")
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    with pytest.raises(ValueError, match="train.device=cuda, but this torch sees no CUDA device"):
        ActorCriticLearner(cfg.algo, 2, 4, 3, 20, 0.9, device="cuda")
    assert ActorCriticLearner(cfg.algo, 2, 4, 3, 20, 0.9, device="auto").device == torch.device("cpu")
    monkeypatch.setattr(torch.cpu, "_is_avx512_bf16_supported", lambda: False)
    monkeypatch.setattr(torch.cpu, "_is_amx_tile_supported", lambda: False)
    with pytest.raises(ValueError, match="train.precision=bf16 needs bf16 arithmetic on cpu: this CPU has no"):
        ActorCriticLearner(cfg.algo, 2, 4, 3, 20, 0.9, precision="bf16")


def test_bf16_runs_the_matrix_products_in_bf16_and_keeps_fp32_state():
    from macmarl.algorithms.precision import bf16_support

    if not bf16_support(torch.device("cpu"))[0]:
        pytest.skip("this CPU has no bf16 units (the refusal is tested above)")
    learner, batch = _setup()
    torch.manual_seed(1)
    fp32 = learner.update(batch, 0.5)
    bf, _ = _setup(precision="bf16")
    seen = []
    hook = torch.nn.modules.module.register_module_forward_hook(
        lambda m, i, o: seen.append(o.dtype) if isinstance(o, torch.Tensor) else None)
    torch.manual_seed(1)
    try:
        stats = bf.update(batch, 0.5)
    finally:
        hook.remove()
    assert torch.bfloat16 in seen  # the attention block's linear maps ran in bf16
    assert all(p.dtype == torch.float32 for p in (*bf.critic.parameters(), *bf.actor.parameters()))
    assert bf.critic.popart.mu_run.dtype == torch.float64
    assert all(s["exp_avg"].dtype == torch.float32 for s in bf.critic_opt.state.values())
    assert stats["value_loss"] == pytest.approx(fp32["value_loss"], rel=0.05)


def test_checkpoint_loads_across_a_device_mapping(tmp_path):
    """A learner's state saved with ``torch.save`` and read back with a ``map_location`` (as
    checkpoint.load_checkpoint does, onto the CPU) resumes identically."""
    learner, batch = _setup()
    learner.update(batch, 0.5)
    torch.save(learner.state_dict(), tmp_path / "s.pt")
    state = torch.load(tmp_path / "s.pt", map_location=lambda storage, loc: storage.cpu(), weights_only=False)
    other, _ = _setup(["seed=1"])
    other.load_state_dict(state)
    for a, b in zip(learner.actor.parameters(), other.actor.parameters()):
        assert torch.equal(a, b)
    torch.manual_seed(5)
    ref = learner.update(batch, 0.5)
    torch.manual_seed(5)
    assert other.update(batch, 0.5) == ref


def test_train_precision_and_device_values_are_validated_by_name():
    from macmarl.config import ConfigError, validate_config

    validate_config(compose_config(TINY + ["train.precision=bf16", "train.device=auto"]))
    with pytest.raises(ConfigError, match="train.precision='fp16' must be one of fp32, bf16"):
        validate_config(compose_config(TINY + ["train.precision=fp16"]))
    with pytest.raises(ConfigError, match="train.device='gpu' must be one of cpu, cuda, auto"):
        validate_config(compose_config(TINY + ["train.device=gpu"]))
