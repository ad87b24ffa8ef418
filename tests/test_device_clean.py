"""Every learner's update is device-clean, and the code a CUDA run takes runs on the CPU.

A tensor made without an explicit device (``torch.zeros(E)`` beside tensors on the learner's
device) is the bug that stops a CUDA run at its first update. The guard makes every such tensor
land on ``meta``: mixed with the CPU learner's tensors it raises "Tensor on device cpu is not on
the expected device meta", as a CPU tensor mixed with CUDA ones would. One full update of every
learner (``conf/algo``: ACAC, its ablations and the baselines) runs under it on one env of each
family, once through the CPU kernels and once through what a CUDA run takes: the tensor-op path
(``tensor_op_path``), a trained copy of the collection actor published back (``publish_actor``)
and bf16 autocast (the CPU's emulation; ``check_precision`` is patched where the CPU lacks bf16
units). Also here: ``batch_to`` to another device through pinned memory, FlatAdam's state
loaded onto another learner's parameters, and the CUDA branch of the bf16 check.
"""

from __future__ import annotations

import contextlib
import dataclasses
from pathlib import Path

import numpy as np
import pytest
import torch
from train_config_helpers import TINY, compose_config

from macmarl.algorithms import build_learner
from macmarl.algorithms import learner as learner_module
from macmarl.algorithms.learner import batch_to
from macmarl.algorithms.precision import check_precision
from macmarl.buffer import build_batch
from macmarl.networks.kernel_arrays import tensor_op_path
from macmarl.runner import Runner
from macmarl.trainer import default_core_factory

ALGOS = sorted(p.stem for p in (Path(__file__).parents[1] / "conf" / "algo").glob("*.yaml") if not p.stem.startswith("_"))
# ... and the options that add a pass of their own: "<algo> <override> ..."
ALGOS += ["acac_vanilla algo.faithful_bootstrap_time=true", "acac algo.critic_dropout_always=false"]
ENVS = ["bp6", "ovcA7", "mpe_spread3"]  # one env of each family: BoxPushing, Overcooked, MPE (adapter)
GAMMA = 0.9
_BATCHES: dict[str, tuple] = {}


def no_default_device() -> contextlib.AbstractContextManager:
    """Tensors made without a device land on ``meta`` while active (see the module docstring)."""
    return torch.device("meta")


def _config(env: str, algo: str):
    """The tiny config of ``algo`` ("<name> [override ...]") on ``env``."""
    name, *more = algo.split()
    return compose_config(TINY + [f"env={env}", f"algo={name}", "env.max_len=20", *more])


def _batch(env: str):
    """``(core shape, batch)`` of one collection on ``env`` (uniform actions), shared by every learner."""
    if env not in _BATCHES:
        if env.startswith("mpe"):
            pytest.importorskip("mpe2")
        cfg = _config(env, "acac")
        core = default_core_factory(cfg)(2)
        core.reset(seed=0)
        shape = (core.n_agents, core.obs_dim, core.n_actions, int(cfg.env.max_len))
        actor = build_learner(cfg.algo, *shape, GAMMA).actor
        got = Runner(core, actor, np.random.default_rng(0), GAMMA).collect(3, eps=1.0)
        _BATCHES[env] = shape, build_batch(got.episodes, GAMMA)
    return _BATCHES[env]


def _learner(env: str, algo: str, precision: str = "fp32", device: str = "cpu"):
    torch.manual_seed(0)
    shape, batch = _batch(env)
    return build_learner(_config(env, algo).algo, *shape, GAMMA, precision=precision, device=device), batch


@pytest.fixture
def cuda_like(monkeypatch):
    """The CPU takes the branches of a CUDA learner: tensor ops instead of kernels, a trained copy
    of the collection actor, bf16 accepted (CPU autocast emulates it where there are no units)."""
    monkeypatch.setattr(learner_module, "trains_collection_actor", lambda device: False)
    monkeypatch.setattr(learner_module, "check_precision", lambda precision, device: None)
    with tensor_op_path():
        yield


def _assert_finite(stats: dict[str, float]) -> None:
    assert stats and all(np.isfinite(v) for v in stats.values()), stats


def test_the_guard_catches_a_tensor_made_without_a_device():
    x = torch.ones(3)
    with no_default_device():
        with pytest.raises(RuntimeError, match="device"):
            _ = x + torch.zeros(3)  # the GAE bug of issue 21
        assert (x + torch.zeros(3, device=x.device)).device == x.device


@pytest.mark.parametrize("env", ENVS)
@pytest.mark.parametrize("algo", ALGOS)
def test_one_update_makes_no_tensor_off_the_learners_device(algo, env):
    learner, batch = _learner(env, algo)
    with no_default_device():
        _assert_finite(learner.update(batch, 0.5))


@pytest.mark.parametrize("env", ENVS[:2])
@pytest.mark.parametrize("algo", ALGOS)
def test_the_cuda_branches_run_device_clean_and_publish_the_actor(algo, env, cuda_like):
    learner, batch = _learner(env, algo, precision="bf16")
    assert learner.train_actor is not learner.actor
    before = [p.detach().clone() for p in learner.actor.parameters()]
    with no_default_device():
        _assert_finite(learner.update(batch, 0.5))
    trained = list(learner.train_actor.parameters())
    assert any(not torch.equal(a, b) for a, b in zip(before, trained))  # the update moved the actor
    for collect, train in zip(learner.actor.parameters(), trained):  # and publish_actor copied it over
        assert torch.equal(collect, train) and collect.data_ptr() != train.data_ptr()


def test_publish_actor_is_one_copy_of_the_flat_buffer(cuda_like):
    learner, _ = _learner("bp6", "acac")
    flat = learner._actor_flat
    assert all(p.untyped_storage().data_ptr() == flat.untyped_storage().data_ptr() for p in learner.actor.parameters())
    with torch.no_grad():
        learner.actor_opt.flat.add_(1.0)
    learner.publish_actor()
    for collect, train in zip(learner.actor.parameters(), learner.train_actor.parameters()):
        assert torch.equal(collect, train)


def test_a_learner_state_loads_device_clean_onto_other_parameters(cuda_like):
    """FlatAdam's state (step count, moments) and the networks loaded into a new learner land on
    its parameters' device; the next updates agree with the learner the state came from."""
    learner, batch = _learner("bp6", "acac")
    learner.update(batch, 0.5)
    state = learner.state_dict()
    other, _ = _learner("bp6", "acac")
    with no_default_device():
        other.load_state_dict(state)
    flat_state = other.actor_opt._inner.state[other.actor_opt.flat]
    assert {t.device for t in flat_state.values()} == {other.actor_opt.flat.device}
    for a, b in zip(learner.actor.parameters(), other.actor.parameters()):
        assert torch.equal(a, b)
    torch.manual_seed(3)
    want = learner.update(batch, 0.5)
    torch.manual_seed(3)
    with no_default_device():
        assert other.update(batch, 0.5) == want


def test_batch_to_moves_every_tensor_through_pinned_memory(monkeypatch):
    _, batch = _batch("bp6")
    pinned = []
    monkeypatch.setattr(torch.Tensor, "pin_memory", lambda self: pinned.append(self) or self)
    moved = batch_to(batch, torch.device("meta"), pin=True)
    tensors = [f.name for f in dataclasses.fields(batch) if isinstance(getattr(batch, f.name), torch.Tensor)]
    assert tensors and all(getattr(moved, name).device.type == "meta" for name in tensors)
    assert len(pinned) == len(tensors)
    assert batch_to(batch, torch.device("cpu")) is batch


def test_the_bf16_check_reads_the_cuda_device(monkeypatch):
    cuda = torch.device("cuda")
    monkeypatch.setattr(torch.cuda, "get_device_name", lambda device=None: "Test GPU")
    monkeypatch.setattr(torch.cuda, "is_bf16_supported", lambda *a, **k: True)
    check_precision("bf16", cuda)
    monkeypatch.setattr(torch.cuda, "is_bf16_supported", lambda *a, **k: False)
    with pytest.raises(ValueError, match="train.precision=bf16 needs bf16 arithmetic on cuda: Test GPU: bf16 not"):
        check_precision("bf16", cuda)
