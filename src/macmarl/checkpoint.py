"""Atomic checkpoints of a whole training run, and the check that a config may resume one.

A checkpoint holds everything a resumed run needs to continue bit-for-bit: networks,
optimisers, PopArt statistics, counters, every random state (torch, the runners' sampling
generators, the env cores with their generators), the runner/buffer state, and the resolved
config it was written with. It is written to a temporary file and moved into place with
``os.replace``. :func:`read_checkpoint` refuses a corrupt or foreign file;
:func:`config_differences` lists, one ``key: checkpoint X, config Y`` each, the settings in
which a config differs from the checkpoint's. Settings that only say how long or how a run is
driven (:data:`RESUME_MAY_CHANGE`) may change on resume. A setting that is newer than the
checkpoint counts as equal while the config holds its schema default, so runs resume across
versions that add options.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

import torch

from macmarl.atomic import atomic_write
from macmarl.rundir import RunRefused

FORMAT = "macmarl-checkpoint-v1"

# Keys (or key prefixes) a resumed run may set differently: the budget, logging, how often to
# checkpoint, and CPU settings that do not change results.
RESUME_MAY_CHANGE = ("total_timesteps", "resume", "overwrite", "run_dir", "experiment", "logger",
                     "train.max_iterations", "train.checkpoint_every", "train.torch_threads",
                     "train.deterministic", "train.device")  # a run may move to another device
_ABSENT = object()


class CheckpointError(RunRefused):
    """A checkpoint that cannot be used to resume this run."""


def save_checkpoint(path: Path, payload: dict[str, Any]) -> None:
    atomic_write(path, lambda fh: torch.save({"format": FORMAT, **payload}, fh))


def read_checkpoint(path: Path) -> dict[str, Any]:
    """The payload of the checkpoint at ``path``; :class:`CheckpointError` when unreadable or foreign."""
    try:
        data = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as exc:  # noqa: BLE001 - any unpickling failure means a corrupt file
        reason = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
        raise CheckpointError(f"checkpoint {path} is corrupt or unreadable ({type(exc).__name__}: {reason}); "
                              "refusing to resume: move it away, or start again with overwrite=true") from exc
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        found = data.get("format") if isinstance(data, dict) else type(data).__name__
        raise CheckpointError(f"{path} is not a macmarl checkpoint (format {found!r}, expected {FORMAT!r})")
    return data


def saved_config(data: Mapping[str, Any]) -> dict[str, Any]:
    """The resolved config a checkpoint was written with.

    Checkpoints written before the full config was stored carry its env, algo, seed and the
    train settings that shape a run in ``meta``; the rest of their config is not known, and
    the keys missing from what is returned are then judged as new keys.
    """
    if "config" in data:
        return dict(data["config"])
    meta = data.get("meta", {})
    return {"seed": meta.get("seed"), "env": meta.get("env_config", {}), "algo": meta.get("algo_config", {}),
            "train": meta.get("train_shape", {})}


def flatten(tree: Mapping[str, Any], schema: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"a": {"b": 1}}`` -> ``{"a.b": 1}``, descending only where ``schema`` has a group of settings.

    A dict the schema holds as one value (``env.kwargs``) stays one value, so a key added to or
    dropped from it is a difference like any other.
    """
    flat: dict[str, Any] = {}
    for key, value in tree.items():
        group = schema.get(key)
        if isinstance(value, Mapping) and isinstance(group, Mapping) and group:
            flat.update(flatten(value, group, f"{prefix}{key}."))
        else:
            flat[f"{prefix}{key}"] = value
    return flat


def _may_change(key: str) -> bool:
    return any(key == k or key.startswith(k + ".") for k in RESUME_MAY_CHANGE)


def config_differences(saved: Mapping[str, Any], current: Mapping[str, Any],
                       defaults: Mapping[str, Any]) -> list[str]:
    """``key: checkpoint X, config Y`` for each setting that forbids resuming ``saved`` with ``current``.

    All three are nested dicts of resolved values; ``defaults`` holds the schema's. A key absent
    from ``saved`` is new since the checkpoint was written: it differs only when ``current``
    holds another value than its default. A key absent from ``current`` (an option that no
    longer exists) is not a difference: nothing can honour it any more.
    """
    old, new, default = (flatten(tree, defaults) for tree in (saved, current, defaults))
    diffs = []
    for key, value in new.items():
        if _may_change(key):
            continue
        before = old.get(key, _ABSENT)
        if before is _ABSENT:
            if default.get(key, _ABSENT) != value:
                diffs.append(f"{key}: checkpoint has no such setting (written before it existed), config {value}")
        elif before != value:
            diffs.append(f"{key}: checkpoint {before}, config {value}")
    return diffs
