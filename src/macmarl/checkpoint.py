"""Atomic checkpoints of a whole training run and their validation on resume.

A checkpoint holds everything a resumed run needs to continue bit-for-bit: networks,
optimisers, PopArt statistics, counters, every random state (torch, the runners' sampling
generators, the env cores with their generators) and the runner/buffer state. It is written
to a temporary file and moved into place with ``os.replace``. Loading refuses a corrupt
file or one written for another env, algorithm, seed or network shape, naming the difference.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import torch

FORMAT = "macmarl-checkpoint-v1"


class CheckpointError(RuntimeError):
    """A checkpoint that cannot be used to resume this run."""


def save_checkpoint(path: Path, payload: dict[str, Any]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    torch.save({"format": FORMAT, **payload}, tmp)
    os.replace(tmp, path)


def load_checkpoint(path: Path, expected_meta: dict[str, Any]) -> dict[str, Any]:
    """Load ``path`` and check its ``meta`` against ``expected_meta`` (every key must match)."""
    try:
        data = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as exc:  # noqa: BLE001 - any unpickling failure means a corrupt file
        raise CheckpointError(f"checkpoint {path} is corrupt or unreadable ({type(exc).__name__}: {exc}); "
                              "refusing to resume (move it away or run with overwrite=true)") from exc
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise CheckpointError(f"{path} is not a macmarl checkpoint (format {data.get('format') if isinstance(data, dict) else type(data)!r})")
    meta = data.get("meta", {})
    diffs = [f"{k}: checkpoint has {meta.get(k)!r}, this run has {v!r}" for k, v in expected_meta.items()
             if meta.get(k) != v]
    if diffs:
        raise CheckpointError(f"checkpoint {path} does not match this run: " + "; ".join(diffs))
    return data
