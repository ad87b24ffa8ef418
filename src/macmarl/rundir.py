"""The run directory of one training run: what it holds, its state, and what a start may do with it.

A run directory holds ``metrics.csv``, ``config.yaml``, ``status.json``, ``checkpoints/`` and,
for runs of the Hydra app, ``.hydra/`` and ``train.log``. :func:`run_state` is the one rule for
whether a run is finished, can be resumed from a checkpoint, or starts afresh (the trainer and
the benchmark scripts use it). :func:`plan_start` decides what a start does with a directory,
and refuses with :class:`RunRefused` whatever would damage a record of earlier work. Both only
read: a refused start leaves every file of the run as it was.
"""

from __future__ import annotations

import json
import logging
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

log = logging.getLogger("macmarl")

RUN_FILES = ("metrics.csv", "status.json", "checkpoints", "config.yaml", ".hydra", "train.log")
CHECKPOINT = Path("checkpoints") / "last.pt"

RunState = Literal["finished", "resumable", "fresh"]


class RunRefused(RuntimeError):
    """A start refused before it wrote anything; the message is one line: what is wrong, what to do."""


def read_status(run_dir: Path) -> dict[str, Any]:
    """``status.json`` of ``run_dir`` (updated at every evaluation), or ``{}`` when absent or unreadable."""
    try:
        status = json.loads((Path(run_dir) / "status.json").read_text())
    except (OSError, ValueError):
        return {}
    return status if isinstance(status, dict) else {}


def run_state(run_dir: str | Path) -> RunState:
    """``finished`` (``status.json`` says so), ``resumable`` (a checkpoint to continue from) or ``fresh``.

    ``fresh`` covers an absent or empty directory and a run killed before its first
    checkpoint: starting it again loses nothing that was finished.
    """
    run_dir = Path(run_dir)
    if read_status(run_dir).get("status") == "finished":
        return "finished"
    return "resumable" if (run_dir / CHECKPOINT).is_file() else "fresh"


@dataclass(frozen=True)
class StartPlan:
    """What a start does with its run directory (see :func:`plan_start`)."""

    resume: bool  # continue from the checkpoint
    finished: bool  # the run is marked finished (a resume then has nothing to do unless the budget grew)
    clear: tuple[str, ...]  # run files to delete once the start is accepted


def recorded_curve(run_dir: Path) -> tuple[int, str] | None:
    """``(evaluations, last timestep)`` of the curve in ``run_dir/metrics.csv``; ``None`` if it has no row."""
    try:
        with open(Path(run_dir) / "metrics.csv") as fh:
            lines = [line for line in fh.read().splitlines()[1:] if line.strip()]
    except OSError:
        return None
    if not lines:
        return None
    return len(lines), lines[-1].split(",", 1)[0]


def plan_start(run_dir: Path, resume: bool, overwrite: bool) -> StartPlan:
    """Decide what a start with ``resume`` / ``overwrite`` does with ``run_dir``; reads only.

    ``resume=true`` continues from the checkpoint, or starts again a run that has none yet and no
    evaluation either (a job killed before its first checkpoint); a directory whose curve has rows
    but no checkpoint is refused (a fresh clone holds curves without their git-ignored checkpoints),
    unless ``overwrite=true`` replaces it. Otherwise a directory that holds a run is refused
    unless ``overwrite=true`` replaces it.
    """
    run_dir = Path(run_dir)
    existing = tuple(name for name in RUN_FILES if (run_dir / name).exists())
    state = run_state(run_dir)
    has_checkpoint = (run_dir / CHECKPOINT).is_file()
    if resume and has_checkpoint:
        return StartPlan(resume=True, finished=state == "finished", clear=())
    if resume and state == "finished":
        return StartPlan(resume=False, finished=True, clear=())
    if resume:
        curve = recorded_curve(run_dir)
        if curve is not None and not overwrite:
            rows, last = curve
            raise RunRefused(
                f"run directory {run_dir} holds a curve ({rows} evaluations, last at {last} timesteps) but no "
                f"checkpoint ({CHECKPOINT}), so resume=true cannot continue it and starting again would replace "
                "it: restore its resume point (macmarl-reproduce does so for a committed one), overwrite=true "
                "replaces the curve, or choose another run_dir or seed")
        if existing:
            log.warning("%s has no checkpoint yet; resume=true starts the run from the beginning", run_dir)
        return StartPlan(resume=False, finished=False, clear=existing)
    if existing and not overwrite:
        status = read_status(run_dir)
        if state == "finished":
            held, advice = (f"a finished run ({status.get('timesteps', 0)} timesteps)",
                            "resume=true with a larger total_timesteps trains it further")
        elif status.get("status"):
            held, advice = f"a {status['status']} run ({status.get('timesteps', 0)} timesteps)", "resume=true continues it"
        else:
            held, advice = f"files of a run ({', '.join(existing)})", "resume=true continues it"
        raise RunRefused(f"run directory {run_dir} already holds {held}: {advice}, overwrite=true replaces it, "
                         "or choose another run_dir or seed")
    return StartPlan(resume=False, finished=False, clear=existing)


def clear_run_files(run_dir: Path, names: tuple[str, ...]) -> None:
    """Delete the named run files of ``run_dir`` (the start that replaces them was accepted)."""
    for name in names:
        path = Path(run_dir) / name
        if path.is_dir():
            shutil.rmtree(path)
        elif path.exists():
            path.unlink()
