"""Checkpoints and resume: a crashed-and-resumed run ends with the same metrics.csv as an
uninterrupted one (a toy core, and bp6 / ovcA7 whose numba cores are checkpointed as arrays in
the middle of episodes); so does one stopped by Ctrl-C/SIGTERM; a second Ctrl-C leaves the run
``interrupted``; a config may resume a checkpoint that predates a new option set to its default."""

import csv
import json
import logging
import os
import signal

import numpy as np
import pytest
import torch
from train_config_helpers import TINY, compose_config
from train_toy_env import ToyMacroCore

import macmarl_envs
from macmarl.checkpoint import FORMAT, config_differences, read_checkpoint
from macmarl.interrupt import StopOnSignal, TrainingInterrupted
from macmarl.rundir import RunRefused
from macmarl.trainer import run_training
from macmarl_envs.overcooked.core import OvercookedCore


def make_toy(num_envs):
    return ToyMacroCore(num_envs=num_envs, max_cycles=20)


def _rows(path):
    with open(path) as f:
        return [{k: v for k, v in row.items() if not k.startswith("time/")} for row in csv.DictReader(f)]


class Crash(Exception):
    """What the test's ``after_iteration`` hook raises to kill a run."""


def crash_after(iteration):
    def hook(counters):
        if counters["iteration"] >= iteration:
            raise Crash(f"killed after iteration {counters['iteration']}")

    return hook


@pytest.mark.parametrize("collection", ["faithful", "continuous"])
def test_crashed_and_resumed_run_matches_uninterrupted(tmp_path, collection):
    over = TINY + ["train.max_iterations=12", "train.checkpoint_every=3", f"train.collection={collection}"]
    full = run_training(compose_config(over), tmp_path / "full", make_core=make_toy)
    with pytest.raises(Crash):
        run_training(compose_config(over), tmp_path / "killed", make_core=make_toy, after_iteration=crash_after(7))
    assert len(_rows(tmp_path / "killed" / "metrics.csv")) == 3  # evals at iterations 2, 4, 6 (ckpt at 6)
    resumed = run_training(compose_config(over + ["resume=true"]), tmp_path / "killed", make_core=make_toy)
    assert resumed.iterations == full.iterations == 12
    a, b = _rows(tmp_path / "full" / "metrics.csv"), _rows(tmp_path / "killed" / "metrics.csv")
    assert len(a) == 6 and a == b


class StaggeredOvercooked(OvercookedCore):
    """ovcA7's core whose copies' first episodes are cut 0, 3, 6, ... steps short.

    Under a near-random policy no ovcA7 episode ends before its step limit, so every copy would
    truncate at the same step and each iteration would end between episodes; staggering the
    first episodes puts the copies' episode ends at different steps.
    """

    def reset(self, seed=None, options=None):
        out = super().reset(seed, options)
        self._t[:] = np.arange(self.num_envs) * 3 % self.max_cycles
        return out


def staggered_ovcA7(num_envs):
    core = macmarl_envs.make_vec("ovcA7", num_envs=num_envs, max_cycles=20)
    core.__class__ = StaggeredOvercooked
    return core


@pytest.mark.parametrize("env", ["bp6", "ovcA7"])
def test_resume_from_a_mid_episode_checkpoint_of_a_numba_core_matches_uninterrupted(tmp_path, env):
    # Continuous collection keeps episodes running across iterations, so the checkpoint at
    # iteration 4 holds env copies (the numba cores' state arrays) in the middle of their episodes.
    over = TINY + [f"env={env}", "env.max_len=20", "train.max_iterations=8", "train.checkpoint_every=4",
                   "train.collection=continuous"]
    make_core = staggered_ovcA7 if env == "ovcA7" else None  # bp6's episodes end early by themselves
    full = run_training(compose_config(over), tmp_path / "full", make_core=make_core)
    with pytest.raises(Crash):
        run_training(compose_config(over), tmp_path / "killed", make_core=make_core, after_iteration=crash_after(5))
    ckpt = read_checkpoint(tmp_path / "killed" / "checkpoints" / "last.pt")  # weights_only: no object pickled
    assert ckpt["counters"]["iteration"] == 4
    core_arrays = ckpt["runner"]["core"]["arrays"]
    assert ("_pos" in core_arrays) if env == "bp6" else ("kitchen" in core_arrays)  # the rules' state as arrays
    assert ((ckpt["runner"]["t"] > 0) & (ckpt["runner"]["t"] < 20)).any(), "no env copy was in mid-episode"
    assert ckpt["runner"]["buffer"] is not None  # continuous collection carries its episodes in flight
    resumed = run_training(compose_config(over + ["resume=true"]), tmp_path / "killed", make_core=make_core)
    assert resumed.iterations == full.iterations == 8
    a, b = _rows(tmp_path / "full" / "metrics.csv"), _rows(tmp_path / "killed" / "metrics.csv")
    assert len(a) == 4 and a == b


def test_resume_before_first_checkpoint_starts_again(tmp_path):
    # A job killed before its first checkpoint (a preempted Slurm job, say) is requeued with
    # resume=true. Its evaluations are a curve that resume=true cannot continue, so it is refused
    # (as a committed curve without its git-ignored checkpoint is); overwrite=true starts it again,
    # and it ends like an uninterrupted run.
    over = TINY + ["train.max_iterations=6", "train.checkpoint_every=100"]
    full = run_training(compose_config(over), tmp_path / "full", make_core=make_toy)
    with pytest.raises(Crash):
        run_training(compose_config(over), tmp_path / "killed", make_core=make_toy, after_iteration=crash_after(3))
    assert not (tmp_path / "killed" / "checkpoints" / "last.pt").exists()
    with pytest.raises(RunRefused, match="holds a curve"):
        run_training(compose_config(over + ["resume=true"]), tmp_path / "killed", make_core=make_toy)
    resumed = run_training(compose_config(over + ["resume=true", "overwrite=true"]), tmp_path / "killed",
                           make_core=make_toy)
    assert resumed.iterations == full.iterations == 6
    assert _rows(tmp_path / "full" / "metrics.csv") == _rows(tmp_path / "killed" / "metrics.csv")


def test_a_larger_budget_continues_a_finished_run(tmp_path):
    over = TINY + ["train.checkpoint_every=100"]
    run_training(compose_config(over + ["train.max_iterations=4"]), tmp_path / "r", make_core=make_toy)
    more = run_training(compose_config(over + ["train.max_iterations=8", "resume=true"]), tmp_path / "r",
                        make_core=make_toy)
    assert more.iterations == 8
    run_training(compose_config(over + ["train.max_iterations=8"]), tmp_path / "full", make_core=make_toy)
    assert _rows(tmp_path / "r" / "metrics.csv") == _rows(tmp_path / "full" / "metrics.csv")


def _rewrite(path, change):
    data = torch.load(path, map_location="cpu", weights_only=True)
    change(data)
    torch.save(data, path)


def test_a_resumed_run_beats_best_pt_not_the_checkpoints_best_return(tmp_path):
    # The checkpoint's best_return predates a better best.pt (as when the best evaluation came after
    # the last checkpoint, and the resumed run, on another device, does not meet it again).
    over = TINY + ["train.checkpoint_every=100"]
    run_training(compose_config(over + ["train.max_iterations=4"]), tmp_path / "r", make_core=make_toy)
    best, last = tmp_path / "r" / "checkpoints" / "best.pt", tmp_path / "r" / "checkpoints" / "last.pt"
    _rewrite(best, lambda d: d.update(return_mean=1e9))
    _rewrite(last, lambda d: d["counters"].update(best_return=float("-inf")))
    kept = best.read_bytes()
    run_training(compose_config(over + ["train.max_iterations=8", "resume=true"]), tmp_path / "r", make_core=make_toy)
    assert best.read_bytes() == kept


def test_without_best_pt_a_resumed_run_must_beat_its_recorded_curve(tmp_path):
    over = TINY + ["train.checkpoint_every=100"]
    run_training(compose_config(over + ["train.max_iterations=4"]), tmp_path / "r", make_core=make_toy)
    best, last = tmp_path / "r" / "checkpoints" / "best.pt", tmp_path / "r" / "checkpoints" / "last.pt"
    best.unlink()
    _rewrite(last, lambda d: d["counters"].update(best_return=float("-inf")))
    run_training(compose_config(over + ["train.max_iterations=8", "resume=true"]), tmp_path / "r", make_core=make_toy)
    returns = [float(row["eval/return_mean"]) for row in _rows(tmp_path / "r" / "metrics.csv")]
    assert len(returns) == 4
    assert best.is_file() == (max(returns[2:]) > max(returns[:2]))
    if best.is_file():
        assert torch.load(best, weights_only=True)["return_mean"] == max(returns)


def _checkpoint_without(path, key):
    """Rewrite the checkpoint at ``path`` as a version without the option ``key`` would have written it."""
    data = torch.load(path, map_location="cpu", weights_only=True)
    group, name = key.split(".")
    del data["config"][group][name]
    torch.save(data, path)


def test_an_option_newer_than_the_checkpoint_resumes_at_its_default_and_is_refused_otherwise(tmp_path):
    over = TINY + ["train.max_iterations=2"]
    run_training(compose_config(over), tmp_path / "r", make_core=make_toy)
    _checkpoint_without(tmp_path / "r" / "checkpoints" / "last.pt", "algo.grad_clip_norm")
    from macmarl.checkpoint import CheckpointError

    with pytest.raises(CheckpointError, match=r"algo.grad_clip_norm: checkpoint has no such setting .*config 0.5"):
        run_training(compose_config(over + ["train.max_iterations=4", "resume=true", "algo.grad_clip_norm=0.5"]),
                     tmp_path / "r", make_core=make_toy)
    result = run_training(compose_config(over + ["train.max_iterations=4", "resume=true"]), tmp_path / "r",
                          make_core=make_toy)
    assert result.iterations == 4


def test_checkpoints_of_the_previous_layout_resume(tmp_path):
    # Checkpoints written before the full config was stored (runs in progress on this machine)
    # carry env, algo, seed and the run-shaping train settings in their meta only.
    over = TINY + ["train.max_iterations=2"]
    run_training(compose_config(over), tmp_path / "r", make_core=make_toy)
    path = tmp_path / "r" / "checkpoints" / "last.pt"
    data = torch.load(path, map_location="cpu", weights_only=True)
    config = data.pop("config")
    assert data["meta"]["algo_config"] == config["algo"] and data["meta"]["env_config"] == config["env"]
    torch.save(data, path)
    assert run_training(compose_config(over + ["train.max_iterations=4", "resume=true"]), tmp_path / "r",
                        make_core=make_toy).iterations == 4
    from macmarl.checkpoint import CheckpointError

    torch.save(data, path)
    with pytest.raises(CheckpointError, match=r"train.n_env: checkpoint 4, config 8"):
        run_training(compose_config(over + ["resume=true", "train.n_env=8", "train.max_iterations=6"]),
                     tmp_path / "r", make_core=make_toy)


def test_config_differences_name_each_key_and_allow_what_may_change():
    defaults = {"seed": 0, "total_timesteps": 10, "algo": {"actor_rnn": 32, "new": 1}, "env": {"kwargs": {}}}
    saved = {"seed": 0, "total_timesteps": 10, "algo": {"actor_rnn": 32, "gone": 3}, "env": {"kwargs": {"a": 1}}}
    same = {"seed": 0, "total_timesteps": 99, "algo": {"actor_rnn": 32, "new": 1}, "env": {"kwargs": {"a": 1}}}
    assert config_differences(saved, same, defaults) == []
    other = {"seed": 1, "total_timesteps": 10, "algo": {"actor_rnn": 64, "new": 2}, "env": {"kwargs": {}}}
    assert config_differences(saved, other, defaults) == [
        "seed: checkpoint 0, config 1", "algo.actor_rnn: checkpoint 32, config 64",
        "algo.new: checkpoint has no such setting (written before it existed), config 2",
        "env.kwargs: checkpoint {'a': 1}, config {}"]


def test_checkpoints_keep_their_format_tag(tmp_path):
    run_training(compose_config(TINY + ["train.max_iterations=2"]), tmp_path / "r", make_core=make_toy)
    data = torch.load(tmp_path / "r" / "checkpoints" / "last.pt", map_location="cpu", weights_only=True)
    assert data["format"] == FORMAT and data["config"]["algo"]["actor_rnn"] == 8


class SignalAtStep(ToyMacroCore):
    """Sends ``signum`` to this process at each of its ``at`` step calls (as Ctrl-C or ``kill`` would)."""

    def __init__(self, num_envs, signum, at):
        super().__init__(num_envs=num_envs, max_cycles=20)
        self.signum, self.at, self.calls = signum, tuple(at), 0

    def step(self, actions):
        self.calls += 1
        if self.calls in self.at:
            os.kill(os.getpid(), self.signum)
        return super().step(actions)

    def __getstate__(self):
        return {**self.__dict__, "at": ()}  # the copy a checkpoint restores sends nothing


@pytest.fixture
def default_signal_handling():
    """Python's own SIGINT/SIGTERM handling, whatever the test runner set up."""
    original = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    yield
    for sig, handler in original.items():
        signal.signal(sig, handler)


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_signal_stops_at_iteration_end_with_checkpoint_and_resumes_exactly(tmp_path, signum, caplog,
                                                                          default_signal_handling):
    over = TINY + ["train.max_iterations=12", "train.checkpoint_every=100"]
    full = run_training(compose_config(over), tmp_path / "full", make_core=make_toy)
    cores = []

    def make_signalling(num_envs):
        cores.append(SignalAtStep(num_envs, signum, at=[150]))
        return cores[-1]

    before = signal.getsignal(signum)
    with caplog.at_level(logging.WARNING, logger="macmarl"):
        with pytest.raises(TrainingInterrupted, match=f"stopped by {signal.Signals(signum).name}") as stop:
            run_training(compose_config(over), tmp_path / "stopped", make_core=make_signalling)
    acknowledged = "press Ctrl-C again to stop now" if signum == signal.SIGINT else "a second SIGTERM stops now"
    assert sum(acknowledged in r.getMessage() for r in caplog.records) == 1
    assert stop.value.exit_code == 128 + signum
    assert signal.getsignal(signum) is before  # handlers put back
    status = json.loads((tmp_path / "stopped" / "status.json").read_text())
    assert status["status"] == "interrupted" and "resume=true" in status["error"]
    assert cores[0].calls > 150  # the iteration in progress was finished, not abandoned
    kept = _rows(tmp_path / "stopped" / "metrics.csv")
    assert 0 < len(kept) < 6  # stopped early, yet without waiting for a periodic checkpoint
    resumed = run_training(compose_config(over + ["resume=true"]), tmp_path / "stopped", make_core=make_toy)
    assert resumed.iterations == full.iterations == 12
    assert _rows(tmp_path / "full" / "metrics.csv") == _rows(tmp_path / "stopped" / "metrics.csv")


def test_a_second_ctrl_c_stops_at_once_and_leaves_the_run_interrupted(tmp_path, default_signal_handling):
    over = TINY + ["train.max_iterations=12", "train.checkpoint_every=2"]
    cores = []

    def make_signalling(num_envs):
        cores.append(SignalAtStep(num_envs, signal.SIGINT, at=[150, 151]))
        return cores[-1]

    with pytest.raises(KeyboardInterrupt):
        run_training(compose_config(over), tmp_path / "r", make_core=make_signalling)
    assert cores[0].calls == 151  # stopped inside the step, not at the end of the iteration
    status = json.loads((tmp_path / "r" / "status.json").read_text())
    assert status["status"] == "interrupted" and "second Ctrl-C" in status["error"]
    assert run_training(compose_config(over + ["resume=true"]), tmp_path / "r", make_core=make_toy).iterations == 12


def test_second_signal_takes_its_usual_effect(default_signal_handling):
    with StopOnSignal() as stop:
        assert signal.getsignal(signal.SIGINT) is not signal.default_int_handler
        os.kill(os.getpid(), signal.SIGINT)
        assert stop.requested and stop.signum == signal.SIGINT
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGINT)
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_signals_handled_or_ignored_by_someone_else_are_left_alone(default_signal_handling):
    def theirs(signum, frame):  # e.g. submitit's SIGTERM handler in a Slurm job
        pass

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, theirs)
    with StopOnSignal():
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
        assert signal.getsignal(signal.SIGTERM) is theirs
