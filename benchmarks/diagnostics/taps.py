"""Recording hooks for the equivalence harness: the same random numbers and dropout masks on
both sides, and the intermediate quantities of one learner update.

* :class:`ActionTape` records the uniform numbers macmarl's runner draws per micro-step and
  feeds them to the reference's sampler (its ``Categorical`` is replaced by inverse-CDF
  sampling with those numbers, the rule macmarl's runner uses: ``count(cdf < u * cdf[-1])``
  over float32 ``numpy.cumsum``), so both pick the same action
  whenever their probabilities agree; it also records both sides' action probabilities.
* :class:`DropoutTape` records every dropout mask of a reference pass and replays it, row for
  row, in macmarl's pass (its training pass also evaluates each episode's last point, which
  the reference's does not: those rows get no dropout and never enter a loss).
* :class:`BackwardTape` records the value of every loss ``backward()`` is called on.
* :func:`watch_step` wraps an optimiser's ``step`` to snapshot gradients, then moments and
  parameters.
"""

from __future__ import annotations

import contextlib
from typing import Any, Callable

import numpy as np
import torch


class ActionTape:
    """Shared action randomness. macmarl side: pass ``rng()`` as the runner's generator and
    :meth:`wrap_core` its core; reference side: :meth:`patch_reference`."""

    def __init__(self, seed: int):
        self._gen = np.random.default_rng(seed)
        self.ours_step = 0  # micro-steps executed by macmarl's core
        self.ref_step = -1  # micro-steps started by the reference runner
        self.u: dict[int, np.ndarray] = {}  # step -> [N, B] uniforms drawn by macmarl
        self.ours_probs: dict[int, np.ndarray] = {}  # step -> [N, B, A]
        self.ref_probs: dict[int, list[np.ndarray]] = {}  # step -> per agent [B, A]
        self.ref_valid: dict[int, np.ndarray] = {}  # step -> [B, N] ready flags
        self._agent = 0
        self._test = False

    # -- macmarl side
    def rng(self) -> Any:
        tape = self

        class _Rng:
            bit_generator = tape._gen.bit_generator

            def random(self, shape):
                u = tape._gen.random(shape)
                tape.u[tape.ours_step] = u.copy()
                return u

        return _Rng()

    def wrap_core(self, core) -> None:
        step = core.step

        def counted(actions):
            out = step(actions)
            self.ours_step += 1
            return out

        core.step = counted

    def wrap_runner(self, runner, runner_module) -> None:
        """Record the policy of every collection step: the fused kernel's ``probs`` when the runner
        has one (``runner._fused``), else what ``runner_module.mixed_probs`` returns."""
        fused = getattr(runner, "_fused", None)
        if fused is not None:
            step = fused.step

            def recorded_step(*args, **kwargs):
                out = step(*args, **kwargs)
                self.ours_probs[self.ours_step] = fused.probs.copy()
                return out

            fused.step = recorded_step
            return
        fn = runner_module.mixed_probs

        def recorded(logits, eps, mask=None):
            p = fn(logits, eps, mask)
            self.ours_probs[self.ours_step] = p.detach().numpy().copy()
            return p

        runner_module.mixed_probs = recorded

    # -- reference side
    def patch_reference(self, controller, controller_module) -> None:
        tape = self
        select = controller.select_action
        categorical = controller_module.Categorical

        def select_action(*args, **kwargs):
            tape._agent = 0
            tape._test = bool(kwargs.get("test_mode", False))
            if not tape._test:  # evaluation keeps the reference's own sampling
                tape.ref_step += 1
                valids = kwargs.get("valids", args[2] if len(args) > 2 else None)
                tape.ref_valid[tape.ref_step] = np.array([[bool(v) for v in env] for env in valids])
            return select(*args, **kwargs)

        class ReplayCategorical:
            def __init__(self, logits):
                self.logits = logits
                self.agent = tape._agent
                tape._agent += 1

            def sample(self):
                if tape._test:
                    return categorical(logits=self.logits).sample()
                full = torch.softmax(self.logits, dim=-1).numpy().astype(np.float32)  # [B, 1, A] per agent
                probs = full.reshape(-1, full.shape[-1])
                tape.ref_probs.setdefault(tape.ref_step, []).append(probs)
                u = tape.u.get(tape.ref_step)
                u = np.zeros(probs.shape[0]) if u is None else u[self.agent]
                cdf = np.cumsum(probs, axis=-1)
                a = (cdf < (u * cdf[:, -1].astype(np.float64))[:, None]).sum(-1)
                return torch.from_numpy(np.minimum(a, probs.shape[-1] - 1).reshape(full.shape[:-1]))

        controller.select_action = select_action
        controller_module.Categorical = ReplayCategorical


class DropoutTape:
    """Replace ``torch.nn.functional.dropout`` (which ``nn.Dropout`` and macmarl's attention call)."""

    def __init__(self):
        self.masks: list[torch.Tensor] = []
        self._orig = torch.nn.functional.dropout

    @contextlib.contextmanager
    def record(self):
        self.masks = []

        def dropout(x, p=0.5, training=True, inplace=False):
            if not training or p == 0.0:
                return x
            mask = torch.empty_like(x).bernoulli_(1.0 - p).div_(1.0 - p)
            self.masks.append(mask)
            return x * mask

        with self._patched(dropout):
            yield self

    @contextlib.contextmanager
    def replay(self, row_maps: dict[int, torch.Tensor]):
        """``row_maps[R_ref]``: macmarl row of each reference row, for passes whose row counts differ.
        Covers macmarl drawing its masks through ``F.dropout`` or, all of a pass at once, through
        ``macmarl.networks.attention.dropout_masks(p, shapes, device)``."""
        import macmarl.networks.attention as attention

        masks = iter(self.masks)
        used = [0]

        def mapped(shape: tuple[int, ...], like: torch.Tensor) -> torch.Tensor:
            m = next(masks)
            used[0] += 1
            if m.shape[0] != shape[0]:
                full = torch.ones(shape, dtype=m.dtype)
                full[row_maps[m.shape[0]]] = m
                m = full
            if tuple(m.shape) != tuple(shape):
                raise RuntimeError(f"dropout call {used[0]}: mask {tuple(m.shape)} for input {tuple(shape)}")
            return m.to(like.dtype)

        def dropout(x, p=0.5, training=True, inplace=False):
            if not training or p == 0.0:
                return x
            return x * mapped(tuple(x.shape), x)

        def dropout_masks(p, shapes, device):
            return [mapped(tuple(sh), torch.empty(0)).to(device) for sh in shapes]

        had = hasattr(attention, "dropout_masks")
        orig_masks = getattr(attention, "dropout_masks", None)
        if had:
            attention.dropout_masks = dropout_masks
        try:
            with self._patched(dropout):
                yield self
        finally:
            if had:
                attention.dropout_masks = orig_masks
        if used[0] != len(self.masks):
            raise RuntimeError(f"macmarl made {used[0]} dropout calls, the reference {len(self.masks)}")

    @contextlib.contextmanager
    def _patched(self, fn: Callable):
        torch.nn.functional.dropout = fn
        try:
            yield
        finally:
            torch.nn.functional.dropout = self._orig


class BackwardTape:
    """Values of the losses ``backward()`` is called on, in call order."""

    def __init__(self):
        self.losses: list[float] = []
        self._orig = torch.Tensor.backward

    @contextlib.contextmanager
    def record(self):
        self.losses = []
        orig = self._orig

        def backward(t, *args, **kwargs):
            self.losses.append(float(t.detach()))
            return orig(t, *args, **kwargs)

        torch.Tensor.backward = backward
        try:
            yield self
        finally:
            torch.Tensor.backward = orig


def watch_step(opt: torch.optim.Optimizer, key: Callable[[torch.Tensor], Any], log: list) -> None:
    """Wrap ``opt.step``: append ``{"grad", "param", "state"}`` dicts keyed by ``key(param)``."""
    step = opt.step

    def watched(*args, **kwargs):
        params = [p for g in opt.param_groups for p in g["params"]]
        grads = {key(p): p.grad.detach().clone() for p in params if p.grad is not None}
        out = step(*args, **kwargs)
        log.append({
            "grad": grads,
            "param": {key(p): p.detach().clone() for p in params},
            "state": {key(p): {k: v.detach().clone() for k, v in opt.state[p].items()} for p in params
                      if opt.state.get(p)},
        })
        return out

    opt.step = watched
