"""A learner on CUDA (``MACMARL_TEST_DEVICE``, see tests/conftest.py): every learner updates there
with no host sync inside its epochs, bf16 computes in the dtypes of the CPU kernels, a resumed run
equals an uninterrupted one and ``train.deterministic=true`` trains. Marked ``cuda``: skipped without a CUDA device;
``benchmarks/gpu_check.sh`` runs them (``--cpu``: on the CPU)."""

from __future__ import annotations

import os

import pytest
import torch
from conftest import test_device
from test_checkpoint import Crash, _rows, crash_after
from test_device_clean import ALGOS, GAMMA, _assert_finite, _batch, _config
from test_precision_bf16 import _dtypes_of_one_update
from train_config_helpers import TINY, compose_config

from macmarl.algorithms import build_learner
from macmarl.algorithms.precision import bf16_support
from macmarl.trainer import run_training

pytestmark = pytest.mark.cuda


def _device() -> torch.device:
    return torch.device(test_device())


def _need_bf16() -> None:
    ok, why = bf16_support(_device())
    if not ok:
        pytest.skip(f"bf16 is refused on {_device()}: {why}")


@pytest.fixture
def deterministic():
    """``train.deterministic=true`` changes process-wide torch settings: undone after the test."""
    yield
    torch.use_deterministic_algorithms(False)


@pytest.mark.parametrize("precision", ["fp32", "bf16"])
@pytest.mark.parametrize("algo", ALGOS)
def test_every_learner_updates_on_the_device(algo, precision):
    if precision == "bf16":
        _need_bf16()
    torch.manual_seed(0)
    shape, batch = _batch("bp6")
    learner = build_learner(_config("bp6", algo).algo, *shape, GAMMA, precision=precision, device=test_device())
    _assert_finite(learner.update(batch, 0.5))
    for collect, train in zip(learner.actor.parameters(), learner.train_actor.parameters()):
        assert collect.device.type == "cpu" and train.device.type == _device().type
        assert torch.equal(collect, train.cpu())  # the collection actor is the trained one


@pytest.mark.parametrize("algo", ALGOS)
def test_no_host_sync_from_the_first_online_critic_pass_to_publish_actor(algo):
    """The epochs (and the TD learner's steps) never wait for the GPU: the losses are read after them."""
    if _device().type != "cuda":
        pytest.skip("host syncs exist only with a device")
    torch.manual_seed(0)
    shape, batch = _batch("bp6")
    learner = build_learner(_config("bp6", algo).algo, *shape, GAMMA, device=test_device())
    values, publish = learner.values, learner.publish_actor

    def watched_values(critic, inputs, dropout):
        if critic is learner.critic and dropout:
            torch.cuda.set_sync_debug_mode("error")
        return values(critic, inputs, dropout)

    def watched_publish():
        torch.cuda.set_sync_debug_mode("default")
        publish()

    learner.values, learner.publish_actor = watched_values, watched_publish
    try:
        _assert_finite(learner.update(batch, 0.5))
    finally:
        torch.cuda.set_sync_debug_mode("default")


def test_bf16_on_the_device_computes_in_the_dtypes_of_the_cpu_kernels():
    _need_bf16()
    with pytest.MonkeyPatch.context() as mp:
        cpu = _dtypes_of_one_update(mp, tensor_ops=False)
    with pytest.MonkeyPatch.context() as mp:
        dev = _dtypes_of_one_update(mp, tensor_ops=_device().type != "cpu", device=test_device())
    assert dev["modules"] == cpu["modules"]
    for key in ("recurrence", "recurrence_backward", "attention", "grads"):
        assert dev[key] == cpu[key] == {torch.float32}, key


def _run_over(iterations: int = 12) -> list[str]:
    return TINY + ["env=bp6", "env.max_len=20", f"train.max_iterations={iterations}", "train.checkpoint_every=3",
                   f"train.device={test_device()}", "train.deterministic=true"]


def test_a_resumed_run_on_the_device_matches_the_uninterrupted_one(tmp_path, deterministic):
    """The dropout masks come from the device's generator: the checkpoint must carry its state."""
    over = _run_over()
    full = run_training(compose_config(over), tmp_path / "full")
    with pytest.raises(Crash):
        run_training(compose_config(over), tmp_path / "killed", after_iteration=crash_after(7))
    resumed = run_training(compose_config(over + ["resume=true"]), tmp_path / "killed")
    assert resumed.iterations == full.iterations == 12
    a, b = _rows(tmp_path / "full" / "metrics.csv"), _rows(tmp_path / "killed" / "metrics.csv")
    assert len(a) >= 2 and a == b


def test_deterministic_training_on_the_device_sets_what_it_needs(tmp_path, deterministic):
    run_training(compose_config(_run_over(iterations=2)), tmp_path / "r")
    assert torch.are_deterministic_algorithms_enabled()
    if _device().type == "cuda":
        assert os.environ["CUBLAS_WORKSPACE_CONFIG"] in (":4096:8", ":16:8")
