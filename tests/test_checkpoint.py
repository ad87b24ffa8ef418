"""Checkpoints: a killed-and-resumed run ends with the same metrics.csv as an uninterrupted one;
corrupt or mismatched checkpoints and existing run directories are refused."""

import csv

import pytest

from macmarl.checkpoint import CheckpointError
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
