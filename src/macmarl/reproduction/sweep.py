"""The sweep runner: which runs of an experiment to start or resume, the checks before any starts,
and running them (several at once, each pinned to a core), each as its own ``macmarl-train``.

Before a sweep starts, every run gets the checks the trainer would make (:func:`plan_sweep`):
its command composes and its values are valid, no other process runs its directory, a curve is
not replaced without ``--restart-lost``, and a checkpoint (or resume point) was trained with the
Overcooked-Large start the sweep asks for; any of these refuses the whole sweep. A run whose
checkpoint or resume point is damaged (truncated, a Git LFS pointer) or of format v1 is skipped,
with a line naming the file (for v1: the script that converts it), and the other runs go on.

Each run is a child process of the same Python interpreter (``python -m macmarl.train``), which
imports the same ``macmarl`` as this process, in the current directory. A SIGTERM to the sweep
(``kill PID``, a scheduler's stop) is passed on to every running run, which checkpoints and stops;
the sweep then saves their resume points and starts nothing more. Ctrl-C reaches the runs from
the terminal itself. The child writes its
own ``train.log`` (its one writer, once the trainer has accepted the start; a crash's traceback
included); its console goes to the sweep's console, each line prefixed with the run.
"""

from __future__ import annotations

import json
import os
import queue
import shlex
import signal
import subprocess
import sys
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from macmarl.atomic import atomic_write_json
from macmarl.provenance import code_version, machine_info, package_source
from macmarl.reproduction.experiments import Experiment
from macmarl.reproduction.layout import Layout
from macmarl.reproduction.resume_points import ResumePointError, save_resume_point, unpack_resume_point
from macmarl.rundir import CHECKPOINT, CONVERT_SCRIPT, lock_holder, recorded_curve, run_state

INTERRUPTED = 130  # a run stopped by Ctrl-C exits 130 (SIGTERM: 143) after writing its checkpoint
INTERRUPTED_CODES = (130, 143)
START_FLAGS = ("run_dir=", "resume=", "overwrite=")  # what the sweep sets per run directory
_print_lock = threading.Lock()


class RunningRuns:
    """The runs' processes that are alive, so that a stop asked of the sweep reaches each of them once."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._procs: set[subprocess.Popen] = set()
        self.stopped_by: int | None = None

    def reset(self) -> None:
        with self._lock:
            self.stopped_by = None

    def add(self, proc: subprocess.Popen) -> None:
        with self._lock:
            self._procs.add(proc)
            if self.stopped_by is not None:  # started while the stop was being handed out
                proc.send_signal(self.stopped_by)

    def discard(self, proc: subprocess.Popen) -> None:
        with self._lock:
            self._procs.discard(proc)

    def stop_all(self, signum: int) -> None:
        """Pass ``signum`` on to every running run (once per sweep: a second would stop them without a checkpoint)."""
        with self._lock:
            if self.stopped_by is not None:
                return
            self.stopped_by = signum
            for proc in self._procs:
                if proc.poll() is None:
                    proc.send_signal(signum)


RUNNING = RunningRuns()


def train_command(env: str, algo: str, seed: int, path: Path, state: str, extra: list[str]) -> list[str]:
    """The ``macmarl-train`` command of one run: resumed from its checkpoint, or started (again)."""
    cmd = ["python", "-m", "macmarl.train", f"env={env}", f"algo={algo}", f"seed={seed}",
           "experiment=paper", "logger=disabled", "logger.progress=lines", f"run_dir={path}"]
    cmd.append("resume=true" if state == "resumable" else "overwrite=true")
    return cmd + extra


def config_overrides(cmd: list[str]) -> list[str]:
    """The config part of a run's command (without its run directory and start flags)."""
    return [a for a in cmd[3:] if not a.startswith(START_FLAGS)]


# ----------------------------------------------------------------------------- checks before a sweep
def env_setting(env_config: dict[str, Any]) -> str | None:
    """The Overcooked-Large start a resolved ``env`` config runs (``None`` for other envs)."""
    if not str(env_config.get("name", "")).endswith("11_N6"):
        return None
    unchopped = bool((env_config.get("kwargs") or {}).get("unchopped_start", False))
    return ("unchopped_start=true (ingredients start unchopped, the paper's setting)" if unchopped
            else "unchopped_start=false (the released code's start, quirk Q1)")


def compose_problem(overrides: list[str]) -> tuple[dict[str, Any] | None, str | None]:
    """``(the resolved config, None)`` of ``macmarl-train <overrides>``, or ``(None, why it would be refused)``.

    The trainer's own checks: the config composes (the app's one-line message) and its values are valid.
    """
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    from macmarl.config import plain_config, validate_config
    from macmarl.train import compose_config, composition_problem

    try:
        cfg = compose_config(overrides)
    except (HydraException, OmegaConfBaseException, ValueError) as exc:
        return None, composition_problem(overrides) or " ".join(str(exc).split())
    try:
        validate_config(cfg)
    except ValueError as exc:
        return None, str(exc)
    return plain_config(cfg), None


def trained_settings(checkpoint: Path, name: Path) -> tuple[str | None, str]:
    """The Overcooked-Large start (:func:`env_setting`) and the ``train.precision`` the checkpoint
    file ``checkpoint`` was trained with.

    ``name`` is the file as the user knows it (the resume point it was unpacked from). A file that
    cannot be read raises :class:`~macmarl.checkpoint.CheckpointError`, one line naming ``name``;
    one with pickled objects (format v1) says how to convert it.
    """
    from macmarl.checkpoint import CheckpointError, PickledFileError, load_file, saved_config

    try:
        data = load_file(checkpoint)
    except PickledFileError:
        raise CheckpointError(
            f"{name} holds pickled Python objects, which can run code when loaded, as checkpoints of format v1 "
            f"(before macmarl-checkpoint-v2) do: if it is one and you trust where it came from, convert it with "
            f"python {CONVERT_SCRIPT} {name} (a checkout's script), then run the sweep again") from None
    except CheckpointError as exc:
        raise CheckpointError(f"{str(exc).replace(str(checkpoint), str(name))}: fetch it again, or move it away "
                              "to start the run again") from None
    config = saved_config(data)
    return env_setting(config.get("env", {})), str(config.get("train", {}).get("precision", "fp32"))


def keep_trained_precision(cmd: list[str], trained: str) -> tuple[list[str], str | None]:
    """``cmd`` resuming at the precision its checkpoint was trained with (a run keeps one precision
    from start to end, whatever the machine it continues on would pick for a new run), or why it
    cannot continue here: bf16 on a CPU without bf16 units."""
    import torch

    from macmarl.algorithms.precision import bf16_support

    if trained == "bf16":
        ok, why = bf16_support(torch.device("cpu"))
        if not ok:
            return cmd, (f"it was trained with train.precision=bf16 and {why}: continue it on a machine with bf16 "
                         "units (its curve and checkpoint stay as they are)")
    rest = [a for a in cmd if not a.startswith("train.precision=")]
    if rest == cmd and trained == "fp32":
        return cmd, None  # no override, and the default (fp32) is what it was trained with
    return [*rest, f"train.precision={trained}"], None


def lost_curve(run: Path) -> bool:
    """A run with evaluations but no checkpoint: starting it again would replace its curve."""
    return run_state(run) == "fresh" and recorded_curve(run) is not None


@dataclass(frozen=True)
class Todo:
    """One run of a sweep: its directory, resume point and command."""

    path: Path
    point: Path
    cmd: list[str]


@dataclass
class Plan:
    """What a sweep does: ``todo``; ``refusals`` (any of them refuses the whole sweep); ``skipped``
    (runs that cannot start, each with why: the others go on)."""

    todo: list[Todo] = field(default_factory=list)
    refusals: list[str] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)


def plan_sweep(layout: Layout, exp: Experiment, runs: list[tuple[str, str, int]], extra: list[str],
               restart_lost: bool, dry_run: bool) -> Plan:
    """The runs to do, restoring resume points where a checkpoint is missing (not in a dry run)."""
    from macmarl.checkpoint import CheckpointError

    plan = Plan()
    composed: dict[tuple[str, ...], tuple[dict[str, Any] | None, str | None]] = {}
    for env, algo, seed in runs:
        path = layout.run_dir(exp.name, env, algo, seed)
        point = layout.resume_point(exp.name, env, algo, seed)
        state = run_state(path)
        if state == "finished":
            continue
        holder = lock_holder(path)
        if holder is not None:
            plan.refusals.append(f"{path} is being run now by {holder}: wait for it to end, or stop it")
            continue
        restore = state == "fresh" and point.exists()
        cmd = train_command(env, algo, seed, path, "resumable" if restore else state,
                            [*exp.overrides_for(env, algo), *extra])
        key = tuple(a for a in config_overrides(cmd) if not a.startswith("seed="))
        if key not in composed:
            composed[key] = compose_problem(config_overrides(cmd))
        cfg, problem = composed[key]
        if problem is not None:
            plan.refusals.append(f"{path}: its command does not start: {problem}")
            continue
        if state == "fresh" and not restore:
            if lost_curve(path) and not restart_lost:
                plan.refusals.append(f"{path}: it has evaluations but neither a checkpoint nor a resume point, and "
                                     "starting it again would replace its curve; pass --restart-lost to start it again")
                continue
            plan.todo.append(Todo(path, point, cmd))
            continue
        with tempfile.TemporaryDirectory() as tmp:  # a resume point is checked before it goes into the run
            checkpoint = Path(tmp) / "last.pt" if restore else path / CHECKPOINT
            try:
                if restore:
                    unpack_resume_point(point, checkpoint)
                trained, trained_precision = trained_settings(checkpoint, point if restore else checkpoint)
            except (ResumePointError, CheckpointError) as exc:
                plan.skipped.append(f"{path}: {exc}")
                continue
            cmd, cannot = keep_trained_precision(cmd, trained_precision)
            if cannot is not None:
                plan.skipped.append(f"{path}: {cannot}")
                continue
            wanted = env_setting(cfg["env"])
            if trained != wanted:
                plan.refusals.append(
                    f"{path}: its checkpoint was trained with {trained}, but this sweep runs {wanted}; refusing to "
                    "resume it with another env setting: run the experiment that matches it, or move the run away")
                continue
            if restore and not dry_run:
                unpack_resume_point(point, path / CHECKPOINT)
                say(f"restored {path / CHECKPOINT} from {point}")
        plan.todo.append(Todo(path, point, cmd))
    return plan


# ----------------------------------------------------------------------------- running
def child_env() -> dict[str, str]:
    """The environment of a run: one thread per library, unbuffered, importing this process's ``macmarl``."""
    env = dict(os.environ, OMP_NUM_THREADS="1", MKL_NUM_THREADS="1", PYTHONUNBUFFERED="1")
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(package_source()), env.get("PYTHONPATH", "")]))
    return env


def say(line: str) -> None:
    """Print one whole line to the sweep's console (runs in several threads print at once)."""
    with _print_lock:
        sys.stdout.write(line if line.endswith("\n") else line + "\n")
        sys.stdout.flush()


def launch(cmd: list[str], path: Path, log: Path, core: int | None) -> tuple[int, float]:
    """Run one command (pinned to ``core``) to its end, its console prefixed with the run; record it in ``log``."""
    argv = [sys.executable, *cmd[1:]] if cmd[0] == "python" else list(cmd)
    if core is not None:
        argv = ["taskset", "-c", str(core), *argv]
        cmd = ["taskset", "-c", str(core), *cmd]
    code = code_version()  # the code the run's process imports
    label = "/".join(Path(path).parts[-3:])
    start = time.perf_counter()
    with subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=child_env(), text=True,
                          errors="replace") as proc:
        assert proc.stdout is not None
        RUNNING.add(proc)
        try:
            for line in proc.stdout:
                say(f"[{label}] {line}")
            rc = proc.wait()
        finally:
            RUNNING.discard(proc)
    wall = time.perf_counter() - start
    with open(log, "a") as f:  # one appended line per run
        f.write(json.dumps({"cmd": shlex.join(cmd), "rc": rc, "wall_s": round(wall, 1), "code": code,
                            "finished_at": time.strftime("%Y-%m-%d %H:%M:%S")}) + "\n")
    return rc, wall


def run_sweep(layout: Layout, name: str, todo: list[Todo], jobs: int, cores_arg: str | None) -> int:
    """Run ``todo`` on ``jobs`` cores (or the listed ``cores``); 130 when stopped, 1 when a run failed."""
    out = layout.experiment(name)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_json(out / "machine.json", machine_info())
    log = out / "commands.jsonl"
    free_cores: queue.Queue[int | None] = queue.Queue()
    if cores_arg:
        cores: list[int | None] = [int(c) for c in cores_arg.split(",")]
        jobs = len(cores)
    else:
        cores = [i % (os.cpu_count() or 1) for i in range(jobs)] if jobs > 1 else [None]
    for core in cores:  # one core per concurrent run
        free_cores.put(core)

    stopping = threading.Event()  # Ctrl-C or SIGTERM: the runs checkpoint and stop, and no new one starts

    def work(item: Todo) -> int:
        core = free_cores.get()
        try:
            if stopping.is_set():
                return INTERRUPTED
            rc, wall = launch(item.cmd, item.path, log, core)
        finally:
            free_cores.put(core)
        if rc in INTERRUPTED_CODES:
            stopping.set()
        say(f"[{'ok' if rc == 0 else f'rc={rc}'}] {item.path} in {wall:.0f} s"
            + ("" if rc in (0, *INTERRUPTED_CODES) else " (its train.log has what happened, if it started)"))
        done = save_resume_point(item.path, item.point)  # a stopped run can go on elsewhere
        if done:
            say(done)
        return rc

    def on_sigterm(signum: int, frame: Any) -> None:
        stopping.set()
        say("SIGTERM: passing it on to the running runs, which checkpoint and stop; run the same command to resume")
        RUNNING.stop_all(signum)

    previous = None
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGTERM, on_sigterm)
    try:
        codes = _run_all(todo, work, jobs, stopping)
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
        RUNNING.reset()
    if stopping.is_set():
        return INTERRUPTED
    return 1 if any(rc != 0 for rc in codes) else 0


def _run_all(todo: list[Todo], work: Any, jobs: int, stopping: threading.Event) -> list[int]:
    with ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        futures = [pool.submit(work, item) for item in todo]
        try:
            codes = [f.result() for f in futures]
        except KeyboardInterrupt:  # the children got the same SIGINT and are checkpointing
            stopping.set()
            say("interrupted: waiting for the running runs to checkpoint; run the same command to resume")
            codes = [f.result() for f in futures]
    return codes
