"""Map the reference's per-agent actor and critic tensors onto macmarl's stacked layout.

The reference keeps one ``AgentCentricGRUActor`` per agent (``nn.Linear`` weights ``[out, in]``,
``nn.GRU`` ``weight_ih_l0 [3H, in]``) and a critic with a vendored GPT-2 block (``Conv1D``
weights ``[in, out]``) and a PopArt head; macmarl stacks agents (``[N, in, out]``) and uses
``nn.Linear`` in the attention block. One :class:`Entry` per macmarl tensor says which
reference tensors it comes from and how; the same entries map weights, gradients and Adam
moments, so every comparison reads both sides in macmarl's layout.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Iterable

import torch
from torch import nn

Transform = Callable[[list[torch.Tensor]], torch.Tensor]


def stack_t(ts: list[torch.Tensor]) -> torch.Tensor:
    """Per-agent ``[out, in]`` -> ``[N, in, out]``."""
    return torch.stack([t.t() for t in ts])


def stack_row(ts: list[torch.Tensor]) -> torch.Tensor:
    """Per-agent ``[d]`` -> ``[N, 1, d]``."""
    return torch.stack([t[None] for t in ts])


def transpose(ts: list[torch.Tensor]) -> torch.Tensor:
    """``Conv1D [in, out]`` -> ``nn.Linear [out, in]``."""
    return ts[0].t()


def same(ts: list[torch.Tensor]) -> torch.Tensor:
    return ts[0]


def scalar64(ts: list[torch.Tensor]) -> torch.Tensor:
    return ts[0].detach().reshape(()).to(torch.float64)


@dataclass
class Entry:
    name: str  # macmarl state-dict key
    ref_names: list[str]  # reference state-dict keys (one per agent for stacked tensors)
    ref: list[torch.Tensor]  # the reference tensors themselves (parameters or statistics)
    to_ours: Transform

    def ours_from(self, tensors: Iterable[torch.Tensor]) -> torch.Tensor:
        return self.to_ours([t.detach() for t in tensors])


_ENCODER = [("fc1.weight", "fc1.weight", stack_t), ("fc1.bias", "fc1.bias", stack_row),
            ("fc2.weight", "fc2.weight", stack_t), ("fc2.bias", "fc2.bias", stack_row),
            ("gru.w_ih", "gru.weight_ih_l0", stack_t), ("gru.w_hh", "gru.weight_hh_l0", stack_t),
            ("gru.b_ih", "gru.bias_ih_l0", stack_row), ("gru.b_hh", "gru.bias_hh_l0", stack_row)]
_ACTOR_HEAD = [("fc3.weight", "fc3.weight", stack_t), ("fc3.bias", "fc3.bias", stack_row),
               ("norm.weight", "ln.weight", stack_row), ("norm.bias", "ln.bias", stack_row),
               ("out.weight", "fc4.weight", stack_t), ("out.bias", "fc4.bias", stack_row)]
_GPT = "centralized_transformer."
_ATTENTION = [("pos.weight", "wpe.weight", same),
              ("ln1.weight", "h.0.ln_1.weight", same), ("ln1.bias", "h.0.ln_1.bias", same),
              ("qkv.weight", "h.0.attn.c_attn.weight", transpose), ("qkv.bias", "h.0.attn.c_attn.bias", same),
              ("attn_proj.weight", "h.0.attn.c_proj.weight", transpose),
              ("attn_proj.bias", "h.0.attn.c_proj.bias", same),
              ("ln2.weight", "h.0.ln_2.weight", same), ("ln2.bias", "h.0.ln_2.bias", same),
              ("fc.weight", "h.0.mlp.c_fc.weight", transpose), ("fc.bias", "h.0.mlp.c_fc.bias", same),
              ("mlp_proj.weight", "h.0.mlp.c_proj.weight", transpose),
              ("mlp_proj.bias", "h.0.mlp.c_proj.bias", same),
              ("ln_f.weight", "ln_f.weight", same), ("ln_f.bias", "ln_f.bias", same)]
_POPART = [("popart.linear.weight", "value.weight", same), ("popart.linear.bias", "value.bias", same),
           ("popart.mu_run", "value.mean", scalar64), ("popart.nu_run", "value.mean_sq", scalar64),
           ("popart.debias", "value.debiasing_term", scalar64)]
# Reference tensors with no macmarl counterpart, and why.
REF_UNMAPPED = {
    "time_embedding.weight": "frozen sinusoidal table (compared separately)",
    _GPT + "wte.weight": "vocabulary-1 token embedding, never read",
    "value.stddev": "PopArt's stored sigma, never read (both sides recompute it from the moments)",
}


def _ref_state(module: nn.Module) -> dict[str, torch.Tensor]:
    return dict(module.named_parameters()) | dict(module.named_buffers())


def actor_entries(ref_actors: list[nn.Module]) -> list[Entry]:
    """Entries of ``StackedActor`` from the reference agents' ``actor_net``s."""
    states = [_ref_state(a) for a in ref_actors]
    rows = [("encoder." + o, "encoder." + r, f) for o, r, f in _ENCODER] + _ACTOR_HEAD
    return [Entry(o, [r] * len(states), [s[r] for s in states], f) for o, r, f in rows]


def critic_entries(ref_critic: nn.Module) -> list[Entry]:
    """Entries of ``AgentCentricCritic`` from the reference ``AgentCentricGRUCritic``."""
    s = _ref_state(ref_critic)
    n = len(ref_critic.encoders)
    out = []
    for o, r, f in _ENCODER:
        names = [f"encoders.{i}.{r}" for i in range(n)]
        out.append(Entry("encoder." + o, names, [s[k] for k in names], f))
    out += [Entry("attention." + o, [_GPT + r], [s[_GPT + r]], f) for o, r, f in _ATTENTION]
    out += [Entry(o, [r], [s[r]], f) for o, r, f in _POPART]
    return out


def coverage(entries: list[Entry], ref_module: nn.Module, ours: nn.Module) -> list[str]:
    """Problems: macmarl tensors without an entry, reference parameters no entry reads."""
    problems = []
    ours_keys = set(ours.state_dict())
    mapped = {e.name for e in entries}
    problems += [f"macmarl {k} has no reference counterpart" for k in sorted(ours_keys - mapped)]
    read = {id(t) for e in entries for t in e.ref}
    for k, p in ref_module.named_parameters():
        if id(p) not in read and not any(k.endswith(u) for u in REF_UNMAPPED):
            problems.append(f"reference {k} is not mapped")
    return problems


@torch.no_grad()
def load_into(entries: list[Entry], ours: nn.Module) -> None:
    """Copy the reference tensors into ``ours`` (parameters and PopArt statistics)."""
    state = ours.state_dict(keep_vars=True)
    for e in entries:
        state[e.name].copy_(e.ours_from(e.ref))


def max_diff(a: torch.Tensor, b: torch.Tensor) -> tuple[float, float]:
    """``(max |a - b|, max |b|)`` in float64."""
    a, b = a.detach().to(torch.float64), b.detach().to(torch.float64)
    if a.shape != b.shape:
        raise ValueError(f"shape mismatch {tuple(a.shape)} vs {tuple(b.shape)}")
    if a.numel() == 0:
        return 0.0, 0.0
    return float((a - b).abs().max()), float(b.abs().max())


def compare_tensors(entries: list[Entry], ours: dict[str, torch.Tensor],
                    ref_of: Callable[[torch.Tensor], torch.Tensor | None]) -> dict[str, tuple[float, float]]:
    """Per entry ``max_diff(ours[name], mapped reference)``; ``ref_of`` picks what to read from each
    reference tensor (itself, its ``.grad``, an Adam moment). Entries ``ref_of`` returns None for are skipped."""
    out = {}
    for e in entries:
        if e.name not in ours:
            continue
        got = [ref_of(t) for t in e.ref]
        if any(g is None for g in got) or ours[e.name] is None:
            continue
        out[e.name] = max_diff(ours[e.name], e.ours_from(got))
    return out


def adam_state_into(entries: list[Entry], ref_opt_state: dict[int, dict], ours_module: nn.Module,
                    ours_opt: torch.optim.Optimizer) -> None:
    """Copy the reference Adam moments and step counts into ``ours_opt`` (macmarl layout)."""
    params = dict(ours_module.named_parameters())
    for e in entries:
        if e.name not in params:
            continue
        states = [ref_opt_state.get(id(t)) for t in e.ref]
        if any(not s for s in states):
            ours_opt.state.pop(params[e.name], None)
            continue
        p = params[e.name]
        ours_opt.state[p] = {
            "step": states[0]["step"].clone().to(torch.float32),
            "exp_avg": e.ours_from([s["exp_avg"] for s in states]).contiguous().clone(),
            "exp_avg_sq": e.ours_from([s["exp_avg_sq"] for s in states]).contiguous().clone(),
        }


# Inverse of each transform: agent ``i``'s reference tensor from the macmarl one.
_INVERSE: dict[Transform, Callable[[torch.Tensor, int], torch.Tensor]] = {
    stack_t: lambda x, i: x[i].t(),
    stack_row: lambda x, i: x[i, 0],
    transpose: lambda x, i: x.t(),
    same: lambda x, i: x,
    scalar64: lambda x, i: x.to(torch.float32),
}


@torch.no_grad()
def store_into_reference(entries: list[Entry], ours: nn.Module) -> None:
    """Copy macmarl's tensors into the reference modules (the inverse of :func:`load_into`)."""
    state = ours.state_dict()
    for e in entries:
        inv = _INVERSE[e.to_ours]
        for i, t in enumerate(e.ref):
            t.copy_(inv(state[e.name], i).reshape(t.shape))


def adam_state_into_reference(entries: list[Entry], ours_module: nn.Module, ours_opt: torch.optim.Optimizer,
                              ref_opts: list[torch.optim.Optimizer]) -> None:
    """Copy macmarl's Adam moments into the reference optimisers: ``ref_opts[i]`` holds agent ``i``'s
    tensors (one optimiser for all: pass it once)."""
    params = dict(ours_module.named_parameters())
    for e in entries:
        p = params.get(e.name)
        if p is None:
            continue
        st = ours_opt.state.get(p)
        inv = _INVERSE[e.to_ours]
        for i, t in enumerate(e.ref):
            opt = ref_opts[min(i, len(ref_opts) - 1)]
            if not st:
                opt.state.pop(t, None)
                continue
            opt.state[t] = {"step": st["step"].clone().to(torch.float32),
                            "exp_avg": inv(st["exp_avg"], i).reshape(t.shape).clone(),
                            "exp_avg_sq": inv(st["exp_avg_sq"], i).reshape(t.shape).clone()}
