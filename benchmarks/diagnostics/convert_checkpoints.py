"""Convert checkpoints of format v1 (pickled env cores) in place to today's format (issue 24 item 6).

    python benchmarks/diagnostics/convert_checkpoints.py runs/acac/ovcA7/seed0/checkpoints/last.pt
    python benchmarks/diagnostics/convert_checkpoints.py benchmarks/results/*/resume   # every .pt / .pt.gz below

macmarl now loads every file it wrote with ``torch.load(weights_only=True)``, which runs no code,
and refuses a v1 checkpoint (its env cores are pickled objects). This script is the one place that
loads such a file with trust: each ``.pt`` (a checkpoint, ``best.pt``, an actor file) or ``.pt.gz``
(a resume point, gunzipped and gzipped back byte-stable as the sweep writes it) is read with
:func:`macmarl.checkpoint.load_file` ``(trust=True)``, which upgrades a v1 payload
(:func:`macmarl.checkpoint.upgrade_v1`: each env core as its state arrays, the rollout buffer of
a faithful runner dropped, since that runner resets every copy at the start of each collection),
written back with :func:`macmarl.checkpoint.save_checkpoint`, and read again without trust to
check it. A file already in today's format is left as it is. Run it only on files you trust:
loading a v1 file runs whatever it pickles.
"""

from __future__ import annotations

import argparse
import gzip
import shutil
import sys
import tempfile
from pathlib import Path
from typing import Sequence

import torch

from macmarl.atomic import atomic_open
from macmarl.checkpoint import FORMAT, CheckpointError, load_file, save_checkpoint
from macmarl.reproduction.resume_points import ResumePointError, unpack_resume_point

SUFFIXES = (".pt", ".pt.gz")


def files_below(paths: Sequence[Path]) -> list[Path]:
    """``paths`` with each directory replaced by the ``.pt`` / ``.pt.gz`` files below it, sorted."""
    found: list[Path] = []
    for path in paths:
        if path.is_dir():
            found += sorted(p for p in path.rglob("*") if p.is_file() and p.name.endswith(SUFFIXES))
        elif path.name.endswith(SUFFIXES):
            found.append(path)
        else:
            raise ValueError(f"{path}: not a directory, .pt or .pt.gz file")
    return found


def _current(path: Path) -> bool:
    """Whether ``path`` already loads without trust and carries today's format tag."""
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except Exception:  # noqa: BLE001 - needs trust, or damaged: load_file says which
        return False
    return isinstance(data, dict) and data.get("format") == FORMAT


def convert_pt(path: Path) -> bool:
    """Convert the checkpoint at ``path`` in place; ``False`` when it already was in today's format."""
    if _current(path):
        return False
    data = load_file(path, trust=True)
    save_checkpoint(path, {k: v for k, v in data.items() if k != "format"})
    load_file(path)  # the converted file loads without trust
    return True


def convert_gz(point: Path) -> bool:
    """Convert the resume point ``point`` in place (gunzip, :func:`convert_pt`, gzip byte-stable)."""
    with tempfile.TemporaryDirectory(dir=point.parent) as tmp:
        plain = Path(tmp) / "last.pt"
        unpack_resume_point(point, plain)
        if not convert_pt(plain):
            return False
        with (open(plain, "rb") as src, atomic_open(point, "wb") as raw,
              gzip.GzipFile(filename="", mode="wb", fileobj=raw, compresslevel=6, mtime=0) as out):
            shutil.copyfileobj(src, out, 1 << 20)
    return True


def convert(path: Path) -> bool:
    """Convert one ``.pt`` or ``.pt.gz`` file in place; ``False`` when there was nothing to do."""
    return convert_gz(path) if path.name.endswith(".gz") else convert_pt(path)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("paths", nargs="+", type=Path, help=".pt / .pt.gz files, or directories to search")
    args = parser.parse_args(argv)
    try:
        files = files_below(args.paths)
    except ValueError as exc:
        print(f"convert_checkpoints: error: {exc}", file=sys.stderr)
        return 2
    failed = 0
    for path in files:
        try:
            print(f"{path}: {'converted to ' + FORMAT if convert(path) else 'already ' + FORMAT}")
        except (CheckpointError, ResumePointError) as exc:
            print(f"{path}: error: {exc}", file=sys.stderr)
            failed += 1
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
