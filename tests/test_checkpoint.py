"""Checkpoints: a killed-and-resumed run ends with the same metrics.csv as an uninterrupted one;
so does one stopped by Ctrl-C/SIGTERM; corrupt or mismatched checkpoints and existing run
directories are refused."""

import csv
import json
import os
import signal

import pytest

from macmarl.checkpoint import CheckpointError
from macmarl.interrupt import StopOnSignal, TrainingInterrupted
from macmarl.trainer import SimulatedKill, run_training
from train_config_helpers import TINY, compose_config
from train_toy_env import ToyMacroCore


def make_toy(num_envs):
    return ToyMacroCore(num_envs=num_envs, max_cycles=20)


def _rows(path):
    with open(path) as f:
        return [{k: v for k, v in row.items() if not k.startswith("time/")} for row in csv.DictReader(f)]


@pytest.mark.parametrize("collection", ["faithful", "continuous"])
def test_killed_and_resumed_run_matches_uninterrupted(tmp_path, collection):
    over = TINY + ["train.max_iterations=12", "train.checkpoint_every=3", f"train.collection={collection}"]
    full = run_training(compose_config(over), tmp_path / "full", make_core=make_toy)
    with pytest.raises(SimulatedKill):
        run_training(compose_config(over), tmp_path / "killed", make_core=make_toy, kill_after_iterations=7)
    assert len(_rows(tmp_path / "killed" / "metrics.csv")) == 3  # evals at iterations 2, 4, 6 (ckpt at 6)
    resumed = run_training(compose_config(over + ["resume=true"]), tmp_path / "killed", make_core=make_toy)
    assert resumed.iterations == full.iterations == 12
    a, b = _rows(tmp_path / "full" / "metrics.csv"), _rows(tmp_path / "killed" / "metrics.csv")
    assert len(a) == 6 and a == b


def test_existing_run_dir_is_never_overwritten_silently(tmp_path):
    over = TINY + ["train.max_iterations=2"]
    run_training(compose_config(over), tmp_path / "r", make_core=make_toy)
    with pytest.raises(FileExistsError, match="resume=true"):
        run_training(compose_config(over), tmp_path / "r", make_core=make_toy)
    run_training(compose_config(over + ["overwrite=true"]), tmp_path / "r", make_core=make_toy)


def test_corrupt_checkpoint_is_refused(tmp_path):
    over = TINY + ["train.max_iterations=2"]
    run_training(compose_config(over), tmp_path / "r", make_core=make_toy)
    ckpt = tmp_path / "r" / "checkpoints" / "last.pt"
    ckpt.write_bytes(ckpt.read_bytes()[:100])
    with pytest.raises(CheckpointError, match="corrupt"):
        run_training(compose_config(over + ["resume=true", "train.max_iterations=4"]), tmp_path / "r",
                     make_core=make_toy)
    assert ckpt.stat().st_size == 100  # left as it was


def test_mismatched_checkpoint_is_refused(tmp_path):
    over = TINY + ["train.max_iterations=2"]
    run_training(compose_config(over), tmp_path / "r", make_core=make_toy)
    with pytest.raises(CheckpointError, match="algo_config"):
        run_training(compose_config(over + ["resume=true", "algo.critic_rnn=16"]), tmp_path / "r",
                     make_core=make_toy)
    with pytest.raises(CheckpointError, match="seed"):
        run_training(compose_config(over + ["resume=true", "seed=5"]), tmp_path / "r", make_core=make_toy)


def test_resume_before_first_checkpoint_starts_again(tmp_path):
    # A job killed before its first checkpoint (a preempted Slurm job, say) is requeued with
    # resume=true: it starts from the beginning and ends like an uninterrupted run.
    over = TINY + ["train.max_iterations=6", "train.checkpoint_every=100"]
    full = run_training(compose_config(over), tmp_path / "full", make_core=make_toy)
    with pytest.raises(SimulatedKill):
        run_training(compose_config(over), tmp_path / "killed", make_core=make_toy, kill_after_iterations=3)
    assert not (tmp_path / "killed" / "checkpoints" / "last.pt").exists()
    resumed = run_training(compose_config(over + ["resume=true"]), tmp_path / "killed", make_core=make_toy)
    assert resumed.iterations == full.iterations == 6
    assert _rows(tmp_path / "full" / "metrics.csv") == _rows(tmp_path / "killed" / "metrics.csv")


def test_finished_run_without_checkpoint_is_not_touched(tmp_path):
    over = TINY + ["train.max_iterations=2"]
    run_training(compose_config(over), tmp_path / "r", make_core=make_toy)
    (tmp_path / "r" / "checkpoints" / "last.pt").unlink()
    with pytest.raises(FileExistsError, match="finished"):
        run_training(compose_config(over + ["resume=true"]), tmp_path / "r", make_core=make_toy)
    assert (tmp_path / "r" / "metrics.csv").exists()


class SignalAtStep(ToyMacroCore):
    """Sends ``signum`` to this process at its ``at``-th step call (as Ctrl-C or ``kill`` would)."""

    def __init__(self, num_envs, signum, at):
        super().__init__(num_envs=num_envs, max_cycles=20)
        self.signum, self.at, self.calls = signum, at, 0

    def step(self, actions):
        self.calls += 1
        if self.calls == self.at:
            os.kill(os.getpid(), self.signum)
        return super().step(actions)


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
def test_signal_stops_at_iteration_end_with_checkpoint_and_resumes_exactly(tmp_path, signum,
                                                                          default_signal_handling):
    over = TINY + ["train.max_iterations=12", "train.checkpoint_every=100"]
    full = run_training(compose_config(over), tmp_path / "full", make_core=make_toy)
    cores = []

    def make_signalling(num_envs):
        cores.append(SignalAtStep(num_envs, signum, at=150))
        return cores[-1]

    before = signal.getsignal(signum)
    with pytest.raises(TrainingInterrupted, match=f"stopped by {signal.Signals(signum).name}") as stop:
        run_training(compose_config(over), tmp_path / "stopped", make_core=make_signalling)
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
