"""Adam over one flat buffer: the learner's optimiser step as one fused kernel call.

torch's fused Adam costs seven ATen calls per parameter tensor on the CPU (~140 per step for
a stacked actor or critic, the largest remaining block of small ops in an update). Here
every parameter becomes a view of one flat tensor, and so does its gradient (autograd then
accumulates into the flat gradient in place), and an inner ``torch.optim.Adam`` steps the
flat tensor. Adam is elementwise, so the arithmetic is that of one optimiser per tensor.

The parameters stay the same ``nn.Parameter`` objects with the same names and shapes, and
``state`` holds per-parameter views of the flat moments, so ``state_dict`` /
``load_state_dict`` use ``torch.optim.Adam``'s format and checkpoints move freely between
the two. ``zero_grad`` zeroes the
flat gradient (gradients are never set to ``None``: they must stay views of it).
"""

from __future__ import annotations

from typing import Any, Iterable

import torch


def view_into(params: list[torch.nn.Parameter], flat: torch.Tensor, attr: str = "data") -> list[tuple[int, int]]:
    """Set ``p.<attr>`` of every parameter to its consecutive slice of ``flat``; returns ``(offset, numel)`` each."""
    slices, offset = [], 0
    for p in params:
        n = p.numel()
        setattr(p, attr, flat[offset:offset + n].view_as(p))
        slices.append((offset, n))
        offset += n
    return slices


def flatten_parameters(params: Iterable[torch.nn.Parameter], pin_memory: bool = False) -> torch.Tensor:
    """One flat tensor holding the parameters' values in order (pinned host memory with
    ``pin_memory``), every parameter made a view of it: a copy between two such modules is one copy."""
    params = list(params)
    with torch.no_grad():
        flat = torch.cat([p.detach().reshape(-1) for p in params])
    if pin_memory:
        flat = flat.pin_memory()
    view_into(params, flat)
    return flat


class FlatAdam(torch.optim.Adam):
    def __init__(self, params: Iterable[torch.nn.Parameter], lr: float, fused: bool = True):
        params = list(params)
        super().__init__(params, lr=lr, fused=fused)
        if len({(p.dtype, p.device) for p in params}) > 1:
            raise ValueError("FlatAdam needs parameters of one dtype on one device")
        flat = flatten_parameters(params)
        grad = torch.zeros_like(flat)
        self._slices = [(p, o, n) for p, (o, n) in zip(params, view_into(params, grad, "grad"))]
        self._flat = torch.nn.Parameter(flat)
        self._flat.grad = grad
        self._inner = torch.optim.Adam([self._flat], lr=lr, fused=fused)

    @property
    def flat(self) -> torch.Tensor:
        """The flat parameter buffer, of which every parameter is a view."""
        return self._flat

    def zero_grad(self, set_to_none: bool = True) -> None:
        self._flat.grad.zero_()

    @torch.no_grad()
    def step(self, closure: Any = None) -> None:
        group, inner = self.param_groups[0], self._inner.param_groups[0]
        for key in ("lr", "betas", "eps", "weight_decay"):  # a scheduler may have changed them
            inner[key] = group[key]
        self._inner.step()
        if not self.state:
            self._expose_state()

    def _expose_state(self) -> None:
        """``self.state[p]``: views of the flat moments (and the one step count), so that
        ``torch.optim.Adam``'s ``state_dict`` and anything reading ``state`` see per-parameter entries."""
        flat = self._inner.state[self._flat]
        for p, o, n in self._slices:
            self.state[p] = {"step": flat["step"], "exp_avg": flat["exp_avg"][o:o + n].view_as(p),
                             "exp_avg_sq": flat["exp_avg_sq"][o:o + n].view_as(p)}

    def state_dict(self) -> dict:
        out = super().state_dict()
        # one step count per parameter, as torch's Adam keeps it: a shared tensor would be
        # incremented once per parameter by an optimiser that loads this state (new dicts: the
        # packed entries are ``self.state``'s own)
        out["state"] = {i: {**entry, "step": entry["step"].clone()} for i, entry in out["state"].items()}
        return out

    def load_state_dict(self, state_dict: dict) -> None:
        super().load_state_dict(state_dict)  # checks the groups; fills self.state per parameter
        per_param = [self.state.get(p) for p, _, _ in self._slices]
        self.state.clear()
        self._inner.state.clear()
        if not any(per_param):
            return
        if not all(per_param):
            raise ValueError("optimiser state covers only some parameters; FlatAdam steps them all together")
        steps = {float(s["step"]) for s in per_param}
        if len(steps) > 1:
            raise ValueError(f"parameters were stepped different numbers of times ({sorted(steps)})")
        flat = self._flat
        self._inner.state[flat] = {  # fused Adam keeps its step count on the parameters' device
            "step": per_param[0]["step"].detach().to(flat.device, torch.float32, copy=True),
            "exp_avg": torch.cat([s["exp_avg"].reshape(-1) for s in per_param]).to(flat.device, flat.dtype),
            "exp_avg_sq": torch.cat([s["exp_avg_sq"].reshape(-1) for s in per_param]).to(flat.device, flat.dtype),
        }
        self._expose_state()
