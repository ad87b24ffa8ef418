"""Name -> environment registry: ``make``, ``make_vec``, ``list_envs`` and PettingZoo registration.

Each env family registers its names here with :func:`register_env`, giving two factories:
one for the batched core (``make_vec``) and one for the PettingZoo view (``make``). Importing
:mod:`macmarl_envs` registers every name also in PettingZoo's registry as
``macmarl/<name>-v0``, so ``pettingzoo.make("parallel", "macmarl/bp10-v0")`` works.
"""

from __future__ import annotations

import difflib
import inspect
from dataclasses import dataclass, field
from typing import Any, Callable

from macmarl_envs.core import VecEnvCore


@dataclass(frozen=True)
class EnvEntry:
    """One registered env name and how to build it."""

    name: str
    vec_factory: Callable[..., VecEnvCore]  # (num_envs=..., max_cycles=..., autoreset=..., **kwargs)
    parallel_factory: Callable[..., Any]  # (max_cycles=..., render_mode=..., **kwargs)
    kwargs: dict[str, Any] = field(default_factory=dict)
    max_cycles: int = 100
    family: str = ""
    description: str = ""


_REGISTRY: dict[str, EnvEntry] = {}


def register_env(entry: EnvEntry) -> None:
    if entry.name in _REGISTRY:
        raise ValueError(f"environment {entry.name!r} is already registered")
    _REGISTRY[entry.name] = entry
    try:
        import pettingzoo

        pettingzoo.register(
            "parallel",
            f"macmarl/{entry.name}-v0",
            entry_point=entry.parallel_factory,
            max_cycles=entry.max_cycles,
            kwargs=dict(entry.kwargs),
        )
    except (ImportError, AttributeError):  # older PettingZoo without a registry
        pass


def get_entry(name: str) -> EnvEntry:
    if name not in _REGISTRY:
        close = difflib.get_close_matches(name, list(_REGISTRY), n=3)
        hint = f"; did you mean {', '.join(close)}?" if close else ""
        raise ValueError(f"unknown env {name!r}{hint} Known envs: {', '.join(sorted(_REGISTRY))}")
    return _REGISTRY[name]


def list_envs(family: str | None = None) -> list[str]:
    """Every registered env name (of ``family``: ``"boxpushing"``, ``"overcooked"``, ``"mpe"``), in registration order."""
    return [name for name, entry in _REGISTRY.items() if family is None or entry.family == family]


def make(name: str, **kwargs: Any):
    """A PettingZoo ``ParallelEnv`` for ``name`` (e.g. ``"bp10"``, ``"ovcA7"``)."""
    entry = get_entry(name)
    return _build(entry, entry.parallel_factory, {"max_cycles": entry.max_cycles, **kwargs})


def make_vec(name: str, num_envs: int = 1, **kwargs: Any) -> VecEnvCore:
    """The batched core of ``name`` with ``num_envs`` copies (auto-reset on by default)."""
    entry = get_entry(name)
    return _build(
        entry, entry.vec_factory, {"num_envs": num_envs, "max_cycles": entry.max_cycles, **kwargs}
    )


def _build(entry: EnvEntry, factory: Callable[..., Any], kwargs: dict[str, Any]) -> Any:
    """Call ``factory`` with the entry's fixed options plus ``kwargs``, naming any unknown option."""
    _check_options(entry.name, factory, kwargs)
    return factory(**{**entry.kwargs, **kwargs})


def _check_options(env_name: str, factory: Callable[..., Any], kwargs: dict[str, Any]) -> None:
    """Raise a ``TypeError`` naming the env, each option ``factory`` does not take, and the valid ones."""
    try:
        params = inspect.signature(factory).parameters
    except (TypeError, ValueError):  # a builtin or C factory: let the call itself complain
        return
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values()):
        return
    accepted = [n for n, p in params.items() if p.kind is not inspect.Parameter.VAR_POSITIONAL]
    unknown = [key for key in kwargs if key not in params]
    if not unknown:
        return
    hints = []
    if "seed" in unknown:
        hints.append("seeding is reset(seed=...), not a constructor option")
    for key in unknown:
        close = difflib.get_close_matches(key, accepted, n=1)
        if close:
            hints.append(f"{key!r}: did you mean {close[0]!r}?")
    hint = f" ({'; '.join(hints)})" if hints else ""
    raise TypeError(
        f"env {env_name!r} takes no option {', '.join(map(repr, unknown))}{hint}; "
        f"its options are: {', '.join(accepted)}"
    )
