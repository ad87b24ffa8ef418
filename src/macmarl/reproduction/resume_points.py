"""Resume points: the tracked, gzipped copy of an unfinished run's last checkpoint.

Checkpoints are not kept in git, so a run that ends unfinished leaves its ``checkpoints/last.pt``
gzipped (byte-stable: no name, no time stamp) at its resume point; a later sweep on another
machine unpacks it into the run directory before the run resumes. A resume point that cannot be
unpacked (truncated, not gzip, a Git LFS pointer that was never fetched) raises
:class:`ResumePointError`, whose message is one line naming the file.
"""

from __future__ import annotations

import gzip
import shutil
import zlib
from pathlib import Path

from macmarl.atomic import atomic_open
from macmarl.rundir import CHECKPOINT, read_status, run_state

LFS_POINTER = b"version https://git-lfs.github.com/spec/"


class ResumePointError(ValueError):
    """A resume point that cannot be unpacked; the message is one line: the file, what is wrong, what to do."""


def save_resume_point(run: Path, point: Path) -> str:
    """Copy ``run``'s checkpoint to ``point`` (gzip, byte-stable) if unfinished; drop it if finished.

    Returns what was done (a line for the log), or ``""``.
    """
    state = run_state(run)
    if state == "finished":
        if point.exists():
            point.unlink()
            return f"dropped {point} (the run is finished)"
        return ""
    if state != "resumable":
        return ""
    with (open(run / CHECKPOINT, "rb") as src, atomic_open(point, "wb") as raw,
          gzip.GzipFile(filename="", mode="wb", fileobj=raw, compresslevel=6, mtime=0) as out):
        shutil.copyfileobj(src, out, 1 << 20)
    size = (run / CHECKPOINT).stat().st_size
    return (f"saved {point} ({point.stat().st_size / 1e6:.1f} MB, checkpoint {size / 1e6:.1f} MB, "
            f"{read_status(run).get('timesteps', '?')} timesteps)")


def unpack_resume_point(point: Path, target: Path) -> None:
    """Unpack ``point`` into the checkpoint file ``target`` (atomically: a damaged point leaves no target)."""
    with open(point, "rb") as fh:
        head = fh.read(len(LFS_POINTER))
    if head == LFS_POINTER:
        raise ResumePointError(f"{point} (a resume point) is a Git LFS pointer, not the file itself: fetch it "
                               "(git lfs pull), or delete it to start the run from the beginning")
    try:
        with gzip.open(point, "rb") as src, atomic_open(target, "wb") as out:
            shutil.copyfileobj(src, out, 1 << 20)
    except (EOFError, gzip.BadGzipFile, zlib.error) as exc:
        reason = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        raise ResumePointError(f"{point} (a resume point) is damaged ({type(exc).__name__}: {reason}): fetch it "
                               "again, or delete it to start the run from the beginning") from None
