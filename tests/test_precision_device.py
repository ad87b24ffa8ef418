"""What a CUDA run needs beyond the CPU's, tested with the CUDA calls patched: ``train.deterministic``
sets cuBLAS's workspace or refuses by name, and checkpoints carry the CUDA generator states (the
dropout masks of a CUDA learner come from them) back into a resumed run."""

from __future__ import annotations

import pytest
import torch
from train_config_helpers import TINY, compose_config
from train_toy_env import ToyMacroCore

from macmarl import trainer
from macmarl.algorithms import precision
from macmarl.checkpoint import read_checkpoint


@pytest.fixture
def deterministic_calls(monkeypatch):
    calls = []
    monkeypatch.setattr(torch, "use_deterministic_algorithms", lambda mode: calls.append(mode))
    monkeypatch.setattr(torch.backends.cudnn, "benchmark", True)
    monkeypatch.delenv("CUBLAS_WORKSPACE_CONFIG", raising=False)
    return calls


def test_deterministic_on_cuda_sets_the_cublas_workspace(deterministic_calls, monkeypatch):
    import os

    precision.use_deterministic_algorithms(torch.device("cuda"))
    assert os.environ["CUBLAS_WORKSPACE_CONFIG"] == ":4096:8" and deterministic_calls == [True]
    assert torch.backends.cudnn.benchmark is False
    monkeypatch.setenv("CUBLAS_WORKSPACE_CONFIG", ":16:8")  # a deterministic value the user chose is kept
    precision.use_deterministic_algorithms(torch.device("cuda"))
    assert os.environ["CUBLAS_WORKSPACE_CONFIG"] == ":16:8"


def test_deterministic_on_cuda_refuses_a_nondeterministic_cublas_workspace(deterministic_calls, monkeypatch):
    monkeypatch.setenv("CUBLAS_WORKSPACE_CONFIG", ":0:0")
    with pytest.raises(ValueError, match="CUBLAS_WORKSPACE_CONFIG set to one of .*the environment sets ':0:0'"):
        precision.use_deterministic_algorithms(torch.device("cuda"))
    assert deterministic_calls == []


def test_deterministic_on_the_cpu_needs_no_cublas_setting(deterministic_calls):
    import os

    precision.use_deterministic_algorithms(torch.device("cpu"))
    assert deterministic_calls == [True] and "CUBLAS_WORKSPACE_CONFIG" not in os.environ


def test_the_trainer_makes_cuda_deterministic_for_train_device_cuda(monkeypatch):
    seen = []
    monkeypatch.setattr(torch.cuda, "is_available", lambda: True)
    monkeypatch.setattr(trainer, "use_deterministic_algorithms", seen.append)
    monkeypatch.setattr(torch, "set_num_threads", lambda n: None)
    trainer._setup_torch(compose_config(TINY + ["train.device=cuda", "train.deterministic=true"]))
    assert seen == [torch.device("cuda")]


def test_cuda_generator_states_are_read_and_restored(monkeypatch):
    states = [torch.arange(4, dtype=torch.uint8), torch.arange(4, 8, dtype=torch.uint8)]
    restored = []
    monkeypatch.setattr(torch.cuda, "is_available", lambda: True)
    monkeypatch.setattr(torch.cuda, "is_initialized", lambda: False)
    assert precision.cuda_rng_states() == []  # a process that never used CUDA has nothing to save
    monkeypatch.setattr(torch.cuda, "is_initialized", lambda: True)
    monkeypatch.setattr(torch.cuda, "get_rng_state_all", lambda: states)
    monkeypatch.setattr(torch.cuda, "device_count", lambda: 1)
    monkeypatch.setattr(torch.cuda, "set_rng_state", lambda state, index: restored.append((state, index)))
    assert precision.cuda_rng_states() == states
    precision.set_cuda_rng_states(states)  # a checkpoint of a two-GPU machine resumed on one
    assert restored == [(states[0], 0)]


def test_checkpoints_carry_the_cuda_generator_states_into_the_resumed_run(tmp_path, monkeypatch):
    state = [torch.tensor([7, 1, 3], dtype=torch.uint8)]
    restored = []
    monkeypatch.setattr(trainer, "cuda_rng_states", lambda: state)
    monkeypatch.setattr(trainer, "set_cuda_rng_states", restored.append)
    over = TINY + ["train.max_iterations=4", "train.checkpoint_every=2"]
    run_dir = tmp_path / "r"
    trainer.run_training(compose_config(over), run_dir, make_core=lambda n: ToyMacroCore(num_envs=n, max_cycles=20))
    saved = read_checkpoint(run_dir / "checkpoints" / "last.pt")["cuda_rng"]
    assert [t.tolist() for t in saved] == [[7, 1, 3]]
    trainer.run_training(compose_config(TINY + ["train.max_iterations=6", "train.checkpoint_every=2", "resume=true"]),
                         run_dir, make_core=lambda n: ToyMacroCore(num_envs=n, max_cycles=20))
    assert len(restored) == 1 and [t.tolist() for t in restored[0]] == [[7, 1, 3]]
