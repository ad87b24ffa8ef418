"""Atomic checkpoints of a whole training run, and the check that a config may resume one.

A checkpoint holds everything a resumed run needs to continue bit-for-bit: networks,
optimisers, PopArt statistics, counters, every random state (torch, the runners' sampling
generators, the env cores with their generators), the runner state, and the resolved config it
was written with. It is written through :func:`macmarl.atomic.atomic_write`.

Every file macmarl writes with :func:`save_checkpoint` (full checkpoints, ``best.pt``, zoo
entries) holds only tensors and plain values (dicts, lists, tuples, str, numbers, None):
NumPy arrays are stored as tensors tagged :data:`NDARRAY` (:func:`to_plain` / :func:`from_plain`),
env cores as their ``get_state()``. So each loads with ``torch.load(weights_only=True)``, which
runs no code; :func:`load_file` refuses a file that needs more, naming it, unless the caller
passes ``trust=True`` (``--trust-file`` on the command line). Format ``v1`` checkpoints (written
before, with pickled env cores) load only under trust and are upgraded on the way in
(:func:`upgrade_v1`; ``benchmarks/diagnostics/convert_checkpoints.py`` converts files in place).

:func:`read_checkpoint` refuses a corrupt or foreign file; :func:`config_differences` lists,
one ``key: checkpoint X, config Y`` each, the settings in which a config differs from the
checkpoint's. Settings that only say how long or how a run is driven (:data:`RESUME_MAY_CHANGE`)
may change on resume. A setting that is newer than the checkpoint counts as equal while the
config holds its schema default, so runs resume across versions that add options.
"""

from __future__ import annotations

import pickle
import zipfile
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import torch

from macmarl.atomic import atomic_write
from macmarl.rundir import CONVERT_SCRIPT, RunRefused

FORMAT = "macmarl-checkpoint-v2"
V1 = "macmarl-checkpoint-v1"  # env cores pickled as objects; actor files of v1 hold only tensors and values
NDARRAY = "__ndarray__"  # {NDARRAY: tensor} stands for a NumPy array in a file
TRUST_HINT = "pass trust=True (macmarl-eval --trust-file) only if you trust where the file came from"

# Keys (or key prefixes) a resumed run may set differently: the budget, logging, how often to
# checkpoint, and CPU settings that do not change results.
RESUME_MAY_CHANGE = ("total_timesteps", "resume", "overwrite", "run_dir", "experiment", "logger",
                     "train.max_iterations", "train.checkpoint_every", "train.torch_threads",
                     "train.deterministic", "train.device")  # a run may move to another device
_ABSENT = object()


class CheckpointError(RunRefused):
    """A checkpoint that cannot be used to resume this run."""


class PickledFileError(CheckpointError):
    """A file that holds pickled Python objects (a v1 checkpoint, or a file made to run code), refused without trust."""


def to_plain(value: Any, where: str = "payload") -> Any:
    """``value`` with every NumPy array as ``{NDARRAY: tensor}`` and NumPy scalars as Python numbers.

    Anything else than tensors, dicts, lists, tuples, str, numbers, bools and None is refused
    with a ``TypeError`` naming where it sits (``where``): a file must not need it unpickled.
    """
    if isinstance(value, np.ndarray):
        if value.dtype == object:
            raise TypeError(f"{where} is an object array; a checkpoint holds numeric arrays only")
        return {NDARRAY: torch.from_numpy(np.ascontiguousarray(value).copy())}
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, dict):
        return {k: to_plain(v, f"{where}.{k}") for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        items = [to_plain(v, f"{where}[{i}]") for i, v in enumerate(value)]
        return items if isinstance(value, list) else tuple(items)
    if value is None or isinstance(value, (torch.Tensor, str, bool, int, float)):
        return value
    raise TypeError(f"{where} is a {type(value).__name__} object; a checkpoint holds tensors, arrays and plain "
                    "values only (store the object's state instead)")


def from_plain(value: Any) -> Any:
    """The inverse of :func:`to_plain`: ``{NDARRAY: tensor}`` back to a NumPy array."""
    if isinstance(value, dict):
        if len(value) == 1 and NDARRAY in value:
            return value[NDARRAY].numpy()
        return {k: from_plain(v) for k, v in value.items()}
    if isinstance(value, list):
        return [from_plain(v) for v in value]
    if isinstance(value, tuple):
        return tuple(from_plain(v) for v in value)
    return value


def save_checkpoint(path: Path, payload: dict[str, Any]) -> None:
    """Write ``payload`` (tagged :data:`FORMAT`) atomically, in a form ``weights_only`` loading reads."""
    plain = to_plain({"format": FORMAT, **payload})
    atomic_write(path, lambda fh: torch.save(plain, fh))


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return f"{type(exc).__name__}: {text.splitlines()[0]}" if text else type(exc).__name__


def load_file(path: str | Path, *, trust: bool = False) -> dict[str, Any]:
    """The decoded payload of a file macmarl wrote, loaded with ``weights_only=True`` (no code runs).

    A file that needs more (pickled objects: a v1 checkpoint, or a file made to run code) is
    refused with :class:`CheckpointError` unless ``trust=True``; a v1 checkpoint is then
    upgraded (:func:`upgrade_v1`). Raises :class:`CheckpointError` for a missing, corrupt or
    foreign file too; the message names the file.
    """
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: no such file")
    if not zipfile.is_zipfile(path):  # torch.save writes zip archives; anything else is damaged or foreign
        raise CheckpointError(f"{path} is corrupt or not a torch checkpoint (not a torch zip archive)")
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as exc:
        if not trust:
            raise PickledFileError(f"{path} holds pickled Python objects, which can run code when loaded (as "
                                   f"checkpoints before {FORMAT} do: {CONVERT_SCRIPT} converts one you trust); "
                                   f"refused: {TRUST_HINT}") from None
        try:
            data = torch.load(path, map_location="cpu", weights_only=False)
        except Exception as exc2:  # noqa: BLE001 - any unpickling failure means a corrupt file
            raise CheckpointError(f"{path} is corrupt or unreadable ({_first_line(exc2)})") from exc
    except Exception as exc:  # noqa: BLE001 - a truncated or damaged archive
        raise CheckpointError(f"{path} is corrupt or unreadable ({_first_line(exc)})") from None
    found = data.get("format") if isinstance(data, dict) else type(data).__name__
    if found == V1:
        return upgrade_v1(data)
    if found != FORMAT:
        raise CheckpointError(f"{path} is not a macmarl checkpoint or was written by an incompatible macmarl "
                              f"version (format {found!r}; this version reads {FORMAT!r} and {V1!r})")
    return from_plain(data)


def upgrade_v1(data: dict[str, Any]) -> dict[str, Any]:
    """A v1 payload in today's form: each runner's pickled env core as its state, a faithful
    runner's rollout buffer dropped (empty at an iteration boundary), NumPy values kept."""
    out = {**data, "format": FORMAT}
    faithful = out.get("meta", {}).get("train_shape", {}).get("collection", "faithful") == "faithful"
    for key in ("runner", "evaluator"):
        if isinstance(out.get(key), dict):
            state = dict(out[key])
            if hasattr(state.get("core"), "get_state"):
                state["core"] = state["core"].get_state()
            if faithful or key == "evaluator":
                state["buffer"] = None
            out[key] = state
    return out


def read_checkpoint(path: Path, *, trust: bool = False) -> dict[str, Any]:
    """The payload of the checkpoint at ``path``; :class:`CheckpointError` when unreadable or foreign."""
    try:
        return load_file(path, trust=trust)
    except CheckpointError as exc:
        raise CheckpointError(f"{exc}; refusing to resume: move it away, or start again with overwrite=true") from None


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
