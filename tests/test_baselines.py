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
from macmarl.algorithms import LEARNERS, LOSSES, ActorCriticLearner, MacroTDLearner, build_learner
from macmarl.algorithms.baselines import own_sequence_terminal, ppo_adv_norm_loss, vanilla_loss
from macmarl.algorithms.components import ppo_loss
from macmarl.algorithms.td_learner import shifted_bootstrap_time
from macmarl.buffer import Episode, build_batch
from macmarl.config import ConfigError
from macmarl.networks.padded_critic import PaddedJointCritic
from macmarl.runner import Runner
from macmarl.trainer import run_training

MACRO_ALGOS = ["acac", "acac_vanilla", "acac_micro_gae", "acac_duplicate", "acac_no_te", "acac_no_sa",
               "acac_eps0.005", "acac_eps0.015", "mac_niacc", "mac_iaicc"]
MICRO_ALGOS = ["mappo", "acac", "mac_niacc", "mac_iaicc"]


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


@pytest.mark.parametrize("env", ["bp6", "ovcA7"])
@pytest.mark.parametrize("algo", MACRO_ALGOS)
def test_algorithm_trains_with_finite_losses(tmp_path, algo, env):
    _assert_trained(*_train(tmp_path, algo, env))


@pytest.mark.parametrize("env", ["bp6_micro", "ovcA7_micro"])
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
    ("acac_eps0.005", "bp6", dict(clip_ratio=0.005, n_epochs=2)),  # the env file's 0.05 used to win
    ("acac_vanilla", "ovcA7", dict(n_epochs=2, clip_ratio=0.05, ent_coef=0.0)),  # read by no TD learner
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
    learner = _learner(algo, core)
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


def _bootstrap_values(learner, batch):
    """The raw target-critic values ``learner.update`` hands to its return target."""
    seen = []
    target = learner.return_target

    def capture(b, values, cfg, gamma):
        seen.append(values.clone())
        return target(b, values, cfg, gamma)

    learner.return_target = capture
    learner.update(batch, 0.5)
    return seen[0]


def test_faithful_bootstrap_time_feeds_the_shifted_times_to_the_bootstrap_pass():
    """Oracle: the quirk's bootstrap values are exactly what the fixed learner's target critic gives
    on a batch whose times were shifted by ``shifted_bootstrap_time`` (dropout off, same weights)."""
    core, batch = _batch()
    off = ["algo.critic_dropout_always=false"]
    fixed = _learner("acac_vanilla", core, off)
    quirk = _learner("acac_vanilla", core, off + ["algo.faithful_bootstrap_time=true"])
    oracle = _learner("acac_vanilla", core, off)
    quirk.load_state_dict(fixed.state_dict())
    oracle.load_state_dict(fixed.state_dict())
    got = _bootstrap_values(quirk, batch)
    assert torch.equal(got, _bootstrap_values(oracle, shifted_bootstrap_time(batch)))
    assert not torch.equal(got, _bootstrap_values(fixed, batch))  # the shifted times reach the critic


def _hand_episode(final_ready, terminated):
    """T = 6, N = 2: agent 0 starts at 0, 2, 5; agent 1 at 0, 4; row 6 says which finished at the last step."""
    ready = np.array([[1, 1], [0, 0], [1, 0], [0, 0], [0, 1], [1, 0], final_ready], bool)
    actions = np.where(ready[:6], 1, -1)
    return Episode(np.zeros((7, 2, 1), np.float32), ready, actions, np.ones(6), terminated, not terminated)


def test_own_sequence_terminal_only_for_the_macro_action_that_ends_a_terminated_episode():
    batch = build_batch([_hand_episode((1, 0), True),  # agent 0's start-5 action ends the episode; agent 1's runs on
                         _hand_episode((1, 0), False),  # the same, truncated: everything bootstraps
                         _hand_episode((1, 1), True),  # both last actions end with the episode
                         _hand_episode((0, 0), True)], 0.9)  # ends inside a dropped partial segment: not terminal
    assert own_sequence_terminal(batch).tolist() == [[True, False, True, False], [False, False, True, False]]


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


@pytest.mark.parametrize("algo,setting,learner", [
    ("acac_vanilla", "algo.n_epochs=5", "MacroTDLearner"),
    ("mac_niacc", "algo.clip_ratio=0.2", "MacroTDLearner"),
    ("mac_iaicc", "algo.ent_coef=0.01", "MacroTDLearner"),
    ("acac", "algo.advantage_at=end", "ActorCriticLearner"),
    ("mappo", "algo.faithful_bootstrap_time=true", "ActorCriticLearner"),
])
def test_a_setting_the_learner_ignores_is_refused_naming_key_and_learner(algo, setting, learner):
    core, _ = _batch()
    key = setting.split("=")[0]
    with pytest.raises(ConfigError, match=f"^{key}=.* trains with {learner}, which does not read {key};"):
        _learner(algo, core, [setting])


def test_time_emb_off_with_actor_time_emb_on_is_refused():
    core, _ = _batch()
    with pytest.raises(ConfigError, match="algo.time_emb=false would change nothing while algo.time_emb_actor=true"):
        _learner("acac", core, ["algo.time_emb=false"])
    critic = _learner("acac_no_te", core).critic  # both off: accepted, no time embedding in the critic
    assert critic.time_emb is None


def test_each_loss_is_registered_once_with_its_learner():
    assert {name: kind.learner for name, kind in LEARNERS.items()} == {
        "ppo": ActorCriticLearner, "ppo_adv_norm": ActorCriticLearner, "vanilla": MacroTDLearner}
    assert LOSSES["ppo"] is ppo_loss and LOSSES["ppo_adv_norm"] is ppo_adv_norm_loss
    assert LOSSES["vanilla"] is vanilla_loss
    assert LEARNERS["ppo"].reads == {"n_epochs", "clip_ratio", "ent_coef", "entropy_of"}
    assert LEARNERS["vanilla"].reads == {"advantage_at", "faithful_bootstrap_time"}
