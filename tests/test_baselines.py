"""Every algorithm of the paper's comparison trains on the one runner/buffer/learner kit.

Each ``algo=`` config trains a few iterations on bp6 and ovcA7 (and the micro baselines on
the micro envs) with finite losses; the baselines' update has the spec's structure (one
critic step, NIACC's end-of-macro-action credit, the time-index switch, configuration errors).
"""

import math

import numpy as np
import pytest
import torch
from train_config_helpers import TINY, compose_config

import macmarl_envs
from macmarl.algorithms import LEARNERS, MacroTDLearner, build_learner
from macmarl.algorithms.baselines import own_sequence_terminal, ppo_adv_norm_loss
from macmarl.algorithms.td_learner import shifted_bootstrap_time
from macmarl.buffer import build_batch
from macmarl.networks.padded_critic import PaddedJointCritic
from macmarl.runner import Runner
from macmarl.trainer import run_training

MACRO_ALGOS = ["acac", "acac_vanilla", "acac_micro_gae", "acac_duplicate", "acac_no_te", "acac_no_sa",
               "acac_eps0.005", "acac_eps0.015", "mac_niacc", "mac_iaicc"]
MICRO_ALGOS = ["mappo", "acac", "mac_niacc", "mac_iaicc"]
REGISTERED = set(macmarl_envs.list_envs())


def _needs(env):
    return pytest.mark.skipif(env not in REGISTERED, reason=f"env {env} is not registered")


def _train(tmp_path, algo, env, iterations=2):
    cfg = compose_config(TINY + [f"algo={algo}", f"env={env}", f"train.max_iterations={iterations}", "seed=2"])
    result = run_training(cfg, tmp_path / "run")
    rows = (tmp_path / "run" / "metrics.csv").read_text().splitlines()
    header = rows[0].split(",")
    last = dict(zip(header, rows[-1].split(",")))
    return result, last


def _assert_trained(result, last, iterations=2):
    assert result.iterations == iterations
    for key in ("losses/value_loss", "losses/policy_loss", "losses/entropy"):
        assert math.isfinite(float(last[key])), f"{key} = {last[key]}"
    assert math.isfinite(result.final_return)


@pytest.mark.parametrize("env", [pytest.param("bp6", marks=_needs("bp6")), pytest.param("ovcA7", marks=_needs("ovcA7"))])
@pytest.mark.parametrize("algo", MACRO_ALGOS)
def test_algorithm_trains_with_finite_losses(tmp_path, algo, env):
    _assert_trained(*_train(tmp_path, algo, env))


@pytest.mark.parametrize("env", [pytest.param("bp6_micro", marks=_needs("bp6_micro")),
                                 pytest.param("ovcA7_micro", marks=_needs("ovcA7_micro"))])
@pytest.mark.parametrize("algo", MICRO_ALGOS)
def test_micro_baselines_train_on_micro_envs(tmp_path, algo, env):
    _assert_trained(*_train(tmp_path, algo, env))


# ---------------------------------------------------------------------- presets
@pytest.mark.parametrize("algo,env,expected", [
    ("acac_vanilla", "bp6", dict(loss="vanilla", return_target="nstep", n_step_td=5, use_popart=False,
                                 c_lr=3e-4, time_emb_actor=True, use_actor_ln=True)),
    ("mac_niacc", "bp10", dict(critic="padded_joint", advantage_at="end", n_step_td=10, c_lr=3e-3,
                               time_emb_actor=False, use_actor_ln=False, use_popart=False)),
    ("mac_iaicc", "ovcA7", dict(critic="padded_per_agent", return_target="nstep_own", n_step_td=5,
                                critic_mlp=[128, 64], critic_rnn=64, c_target_update_freq=32)),
    ("mappo", "bp6_micro", dict(clip_ratio=0.2, gae_lambda=0.95, use_popart=True, eps_start=0.0,
                                c_target_update_freq=16, n_epochs=5, loss="ppo_adv_norm")),
    ("mappo", "ovcB7_micro", dict(clip_ratio=0.2, c_target_update_freq=4)),
    ("acac_eps0.005", "ovcA7", dict(clip_ratio=0.005, n_epochs=5)),
    ("acac_eps0.015", "ovcCR7", dict(clip_ratio=0.015)),
    ("acac", "ovcA7", dict(clip_ratio=0.01, n_epochs=5, use_popart=True)),
])
def test_paper_preset_applies_the_pair_hyperparameters(algo, env, expected):
    algo_cfg = compose_config([f"algo={algo}", f"env={env}", "experiment=paper"]).algo
    for key, value in expected.items():
        got = algo_cfg[key]
        got = list(got) if isinstance(value, list) else getattr(got, "value", got)
        assert got == value, f"{algo} on {env}: algo.{key} = {got}, expected {value}"


# ---------------------------------------------------------------------- update structure
_BATCHES = {}


def _batch(env="bp6", n_episodes=4, seed=0):
    """A batch of random-policy episodes (cached: the tests only read it)."""
    key = (env, n_episodes, seed)
    if key not in _BATCHES:
        core = macmarl_envs.make_vec(env, num_envs=4, max_cycles=30)
        core.reset(seed=seed)
        cfg = compose_config(TINY + ["algo=mac_niacc", f"env={env}"]).algo
        learner = build_learner(cfg, core.n_agents, core.obs_dim, core.n_actions, 30, 0.98)
        episodes = Runner(core, learner.actor, np.random.default_rng(seed), 0.98).collect(n_episodes, 1.0).episodes
        _BATCHES[key] = (core, build_batch(episodes, 0.98))
    return _BATCHES[key]


def _learner(algo, core, extra=()):
    cfg = compose_config(TINY + [f"algo={algo}", *extra]).algo
    return build_learner(cfg, core.n_agents, core.obs_dim, core.n_actions, 30, 0.98)


@pytest.mark.parametrize("algo", ["acac_vanilla", "mac_niacc", "mac_iaicc"])
def test_baseline_update_is_one_critic_and_one_actor_step(algo):
    core, batch = _batch()
    learner = _learner(algo, core, ["algo.n_epochs=5"])
    assert isinstance(learner, MacroTDLearner)
    stats = learner.update(batch, 0.5)
    assert all(math.isfinite(v) for v in stats.values())
    for opt in (learner.critic_opt, learner.actor_opt):
        steps = {int(s["step"]) for s in opt.state.values()}
        assert steps == {1}, f"{algo}: optimiser took {steps} steps, expected exactly one"


def test_niacc_credits_the_segment_where_the_macro_action_ends():
    core, batch = _batch()
    learner = _learner("mac_niacc", core)
    adv = torch.arange(batch.seg_valid.numel(), dtype=torch.float32).reshape(batch.seg_valid.shape)
    got = learner._agent_advantages(batch, adv)
    valid = batch.agent_valid
    for i, e, m in valid.nonzero().tolist():
        end = int(batch.agent_end_step[i, e, m])
        k = int(got[i, e, m].item()) - e * adv.shape[1]
        start, length = int(batch.seg_start_step[e, k]), int(batch.seg_len[e, k])
        assert start <= end < start + length, "the credited segment must contain the macro-action's end"
    vanilla = _learner("acac_vanilla", core)._agent_advantages(batch, adv)
    assert torch.equal(vanilla[valid], torch.gather(adv[None].expand(2, -1, -1), 2, batch.agent_seg)[valid])
    assert not torch.equal(vanilla[valid], got[valid]), "start and end credit should differ on a macro env"


def test_faithful_bootstrap_time_shifts_by_one_joint_position():
    _, batch = _batch()
    shifted = shifted_bootstrap_time(batch)
    for e in range(batch.num_episodes):
        P = int(batch.point_valid[e].sum())
        l = batch.point_time[e, :P] - 1  # l_0..l_K
        want = torch.cat([l[1:], l[-1:] + 1])  # [e_0+1, ..., e_{K-1}+1, e_{K-1}+2]
        assert torch.equal(shifted.point_time[e, :P], want)
        assert torch.all(shifted.point_time[e, P:] == 0)


def test_faithful_bootstrap_time_changes_the_vanilla_targets():
    core, batch = _batch()
    fixed, quirk = _learner("acac_vanilla", core), _learner("acac_vanilla", core, ["algo.faithful_bootstrap_time=true"])
    quirk.load_state_dict(fixed.state_dict())
    torch.manual_seed(0)
    a = fixed.update(batch, 0.5)["value_loss"]
    torch.manual_seed(0)
    b = quirk.update(batch, 0.5)["value_loss"]
    assert a != b


def test_own_sequence_terminal_only_for_the_macro_action_that_ends_a_terminated_episode():
    _, batch = _batch()
    term = own_sequence_terminal(batch)
    n_own = batch.agent_valid.sum(2)
    for i, e in np.ndindex(*term.shape):
        last = int(batch.agent_end_step[i, e, int(n_own[i, e]) - 1])
        episode_end = int(batch.point_time[e, int(batch.seg_valid[e].sum())]) - 1
        assert bool(term[i, e]) == (bool(batch.terminated[e]) and last + 1 == episode_end)


def test_adv_norm_loss_is_scale_invariant():
    torch.manual_seed(0)
    logp, old = torch.randn(2, 3, 4), torch.randn(2, 3, 4)
    adv, valid = torch.randn(2, 3, 4), torch.rand(2, 3, 4) > 0.3
    cfg = type("C", (), {"clip_ratio": 0.2})()
    a, _ = ppo_adv_norm_loss(logp, old, adv, valid, cfg)
    b, _ = ppo_adv_norm_loss(logp, old, 10.0 * adv + 3.0, valid, cfg)
    assert torch.allclose(a, b, atol=1e-5)


def test_configuration_errors_name_the_problem():
    core, _ = _batch()
    with pytest.raises(ValueError, match="use_popart"):
        _learner("acac_vanilla", core, ["algo.use_popart=true"])
    with pytest.raises(ValueError, match="padded_per_agent"):
        _learner("mac_iaicc", core, ["algo.critic=padded_joint"])
    with pytest.raises(ValueError, match="padded_per_agent"):
        _learner("mac_niacc", core, ["algo.critic=padded_per_agent"])
    with pytest.raises(ValueError, match="advantage_at"):
        _learner("mac_niacc", core, ["algo.advantage_at=middle"])
    with pytest.raises(ValueError, match="algo.loss"):
        _learner("acac", core, ["algo.loss=nonsense"])
    with pytest.raises(ValueError, match="n_critics=1"):
        PaddedJointCritic(2, 2, 5, (8, 8), 8, use_popart=True)
    assert set(LEARNERS) >= {"ppo", "vanilla"}


def test_every_micro_env_config_has_mappo_rows():
    """A new ``conf/env/*_micro.yaml`` needs its ``conf/tuning/mappo_<env>.yaml`` (else MAPPO gets ACAC's clip)."""
    from macmarl.train import CONF_DIR

    micro = sorted(p.stem for p in (CONF_DIR / "env").glob("*_micro.yaml"))
    assert micro
    missing = [env for env in micro if not (CONF_DIR / "tuning" / f"mappo_{env}.yaml").exists()]
    assert not missing, f"no MAPPO tuning rows for {missing}"
