"""The count-based novelty bonus (``algo.novelty_coef``, ``acac_novelty``, issue 26): what it
pays per visit, that it shapes only the training rewards, and that it survives checkpoints."""

import csv
import io

import numpy as np
import pytest
import torch
from train_config_helpers import TINY, compose_config
from train_toy_env import ToyMacroCore

from macmarl.checkpoint import from_plain, to_plain
from macmarl.exploration import StateNoveltyBonus
from macmarl.networks import StackedActor
from macmarl.rundir import RunRefused
from macmarl.runner import Runner
from macmarl.trainer import run_training


def test_bonus_is_coef_over_root_visits_and_zero_where_an_episode_ended():
    bonus = StateNoveltyBonus(2.0)
    s = np.array([[0.5, 1.0], [0.5, 1.0], [0.25, 0.0]], np.float32)
    np.testing.assert_allclose(bonus(s, np.array([False, False, False])), [2.0, 2.0 / np.sqrt(2), 2.0])
    np.testing.assert_allclose(bonus(s, np.array([False, True, True])), [2.0 / np.sqrt(3), 0.0, 0.0])
    assert sorted(bonus.counts.values()) == [1, 3]  # ended copies are not counted


def test_counts_survive_a_weights_only_round_trip():
    bonus = StateNoveltyBonus(0.5)
    rng = np.random.default_rng(0)
    for _ in range(5):
        bonus(rng.integers(0, 3, (4, 6)).astype(np.float32), np.zeros(4, bool))
    buf = io.BytesIO()
    torch.save(to_plain(bonus.state_dict()), buf)
    buf.seek(0)
    again = StateNoveltyBonus(0.5)
    again.load_state_dict(from_plain(torch.load(buf, weights_only=True)))
    assert again.counts == bonus.counts and len(again.counts) > 1
    with pytest.raises(ValueError, match="novelty coefficient"):
        StateNoveltyBonus(1.0).load_state_dict(bonus.state_dict())


def _collect(novelty):
    core = ToyMacroCore(num_envs=3, max_cycles=15)
    core.reset(seed=1)
    torch.manual_seed(0)
    actor = StackedActor(core.n_agents, core.obs_dim, core.n_actions, (8, 8), 8, core.max_cycles)
    runner = Runner(core, actor, np.random.default_rng(0), 0.9, novelty=novelty)
    return runner, runner.collect(6, eps=0.5)


def test_the_bonus_shapes_the_training_rewards_only():
    plain_runner, plain = _collect(None)
    runner, shaped = _collect(StateNoveltyBonus(0.3))
    assert len(plain.episodes) == len(shaped.episodes)
    for a, b in zip(plain.episodes, shaped.episodes):
        np.testing.assert_array_equal(a.actions, b.actions)  # the bonus does not touch sampling
        extra = b.reward - a.reward
        assert extra[-1] == 0.0 and np.all(extra[:-1] > 0) and np.all(extra <= 0.3 + 1e-12)
    returns = runner.evaluate(4).returns  # the env's own rewards: what the run without the bonus sees
    assert returns.size and np.array_equal(returns, plain_runner.evaluate(4).returns)
    with pytest.raises(ValueError, match="evaluation runner"):
        Runner(ToyMacroCore(), runner.actor, np.random.default_rng(0), 0.9, record=False,
               novelty=StateNoveltyBonus(1.0))


def _rows(path):
    with open(path) as f:
        return [{k: v for k, v in row.items() if not k.startswith("time/")} for row in csv.DictReader(f)]


class Crash(Exception):
    pass


def _crash_after(iteration):
    def hook(counters):
        if counters["iteration"] >= iteration:
            raise Crash

    return hook


def test_a_run_with_the_bonus_resumes_exactly_and_refuses_another_coefficient(tmp_path):
    make = lambda n: ToyMacroCore(num_envs=n, max_cycles=20)  # noqa: E731
    over = TINY + ["train.max_iterations=10", "train.checkpoint_every=3", "algo.novelty_coef=0.5"]
    run_training(compose_config(over), tmp_path / "full", make_core=make)
    with pytest.raises(Crash):
        run_training(compose_config(over), tmp_path / "killed", make_core=make, after_iteration=_crash_after(7))
    with pytest.raises(RunRefused, match="novelty_coef"):
        run_training(compose_config(over[:-1] + ["algo.novelty_coef=0.25", "resume=true"]), tmp_path / "killed",
                     make_core=make)
    run_training(compose_config(over + ["resume=true"]), tmp_path / "killed", make_core=make)
    assert _rows(tmp_path / "full" / "metrics.csv") == _rows(tmp_path / "killed" / "metrics.csv")
    plain = run_training(compose_config(over[:-1]), tmp_path / "plain", make_core=make)
    assert plain.iterations == 10
    assert _rows(tmp_path / "plain" / "metrics.csv") != _rows(tmp_path / "full" / "metrics.csv")


def test_a_negative_coefficient_is_refused_by_name(tmp_path):
    with pytest.raises(RunRefused, match="algo.novelty_coef=-1.0 must be >= 0"):
        run_training(compose_config(TINY + ["algo.novelty_coef=-1"]), tmp_path / "run",
                     make_core=lambda n: ToyMacroCore(num_envs=n))
