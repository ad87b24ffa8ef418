"""The run directory of one training run: what it holds, its state, and what a start may do with it.

A run directory holds ``metrics.csv``, ``config.yaml``, ``status.json``, ``checkpoints/`` and,
for runs of the Hydra app, ``.hydra/`` and ``train.log``. :func:`run_state` is the one rule for
whether a run is finished, can be resumed from a checkpoint, or starts afresh (the trainer and
the benchmark scripts use it). :func:`plan_start` decides what a start does with a directory,
and refuses with :class:`RunRefused` whatever would damage a record of earlier work. Both only
read: a refused start leaves every file of the run as it was.

One process runs a directory at a time: :class:`RunLock` is an advisory lock
(``fcntl.flock``) on ``run.lock`` in the run directory, which names its holder (PID, host,
start time); the trainer holds it for the whole run, from before its checks to its end. A
second start is refused naming the holder; a lock file left by a process that died is not
locked any more (the kernel drops the lock with the process) and is taken over. The lock file
is removed when the run ends, and so are the directories that taking it created when the start
was refused: a refused start leaves nothing behind.
"""

from __future__ import annotations

import contextlib
import datetime
import json
import logging
import os
import shutil
import socket
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

log = logging.getLogger("macmarl")

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX: runs are not locked
    fcntl = None  # type: ignore[assignment]

RUN_FILES = ("metrics.csv", "status.json", "checkpoints", "config.yaml", ".hydra", "train.log")
CHECKPOINT = Path("checkpoints") / "last.pt"
CONVERT_SCRIPT = "benchmarks/diagnostics/convert_checkpoints.py"  # format v1 checkpoints -> v2, in a checkout
LOCK_FILE = "run.lock"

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
            held = f"a finished run ({status.get('timesteps', 0)} timesteps)"
            advice = ("resume=true with a larger total_timesteps trains it further" if has_checkpoint else
                      f"it has no checkpoint ({CHECKPOINT}), so it cannot be trained further")
        elif status.get("status"):
            article = "an" if str(status["status"])[:1] in "aeiou" else "a"
            held = f"{article} {status['status']} run ({status.get('timesteps', 0)} timesteps)"
            advice = "resume=true continues it"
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


def _describe(holder: dict[str, Any]) -> str:
    if not holder:
        return "another process (it has not written its name yet)"
    return f"pid {holder.get('pid', '?')} on {holder.get('host', '?')} (since {holder.get('started', '?')})"


def _read_holder(fd: int) -> dict[str, Any]:
    try:
        data = json.loads(os.pread(fd, 4096, 0) or b"{}")
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def lock_holder(run_dir: Path) -> str | None:
    """Who runs ``run_dir`` now (``"pid N on host (since ...)"``), or ``None`` when no process holds its lock."""
    if fcntl is None:
        return None
    try:
        fd = os.open(Path(run_dir) / LOCK_FILE, os.O_RDONLY)
    except OSError:
        return None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except OSError:
            return _describe(_read_holder(fd))
        fcntl.flock(fd, fcntl.LOCK_UN)
        return None
    finally:
        os.close(fd)


class RunLock:
    """The lock of one run directory, held from :meth:`acquire` to :meth:`release` (or as a ``with`` block).

    :meth:`acquire` creates the directory if needed and raises :class:`RunRefused` naming the
    holder when another process holds the lock. :meth:`release` removes the lock file, and the
    directories :meth:`acquire` created if they are still empty (the start was refused).
    """

    def __init__(self, run_dir: str | Path):
        self.run_dir = Path(run_dir)
        self.path = self.run_dir / LOCK_FILE
        self._fd: int | None = None
        self._created: list[Path] = []

    def acquire(self) -> None:
        if fcntl is None:
            return
        missing = [d for d in (self.run_dir, *self.run_dir.parents) if not d.exists()]
        self.run_dir.mkdir(parents=True, exist_ok=True)
        self._created = missing  # deepest first
        try:
            self._fd = self._lock()
        except BaseException:
            self._remove_created()
            raise

    def _lock(self) -> int:
        while True:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                holder = _read_holder(fd)
                os.close(fd)
                raise RunRefused(f"run directory {self.run_dir} is being run by {_describe(holder)}: one run per "
                                 f"directory; wait for it to end or stop it (a lock {self.path} left by a process "
                                 "that died is taken over), or choose another run_dir or seed") from None
            try:
                same = os.fstat(fd).st_ino == os.stat(self.path).st_ino
            except FileNotFoundError:
                same = False
            if same:  # not a file its last holder removed while we opened it
                break
            os.close(fd)
        previous = _read_holder(fd)
        if previous:
            log.warning("%s: took over the lock of %s, which no longer runs it", self.run_dir, _describe(previous))
        me = {"pid": os.getpid(), "host": socket.gethostname(),
              "started": datetime.datetime.now().astimezone().isoformat(timespec="seconds")}
        os.ftruncate(fd, 0)
        os.pwrite(fd, (json.dumps(me) + "\n").encode(), 0)
        os.fsync(fd)
        return fd

    def release(self) -> None:
        if self._fd is not None:
            with contextlib.suppress(OSError):
                self.path.unlink()
            os.close(self._fd)  # drops the lock
            self._fd = None
        self._remove_created()

    def _remove_created(self) -> None:
        for directory in self._created:  # deepest first; stops at the first that holds something
            try:
                directory.rmdir()
            except OSError:
                break
        self._created = []

    def __enter__(self) -> RunLock:
        self.acquire()
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()
