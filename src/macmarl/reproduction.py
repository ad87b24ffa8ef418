"""Run the paper's experiments resumably and report them beside the paper's numbers.

``benchmarks/reproduce.py`` is the command line of this module. Each experiment is a grid of
(env, algorithm, seed) runs of ``macmarl-train experiment=paper``. Runs live in
``benchmarks/results/<experiment>/runs/<algo>/<env>/seed<k>/``; a finished run is skipped, an
interrupted one resumes from its checkpoint, so the same command can be re-run to add seeds or
to continue after a crash. Ctrl-C stops every running run at the end of its iteration with a
checkpoint and starts no new one. After the runs, ``macmarl-report`` aggregates the directory
with the paper's curves and final returns (``benchmarks/reference/``) into
``benchmarks/results/<experiment>/report/``. Every command and the machine are recorded beside
the results.

Resume points let a long run continue on another machine: checkpoints are not kept in git
(``.gitignore``), so each unfinished run's ``checkpoints/last.pt`` is also copied, gzipped, to
``benchmarks/results/<experiment>/resume/<algo>/<env>/seed<k>.pt.gz`` (tracked) whenever one of
its runs ends unfinished, and by ``--save-resume-points``. A run directory without a checkpoint
gets it back from its resume point before the run starts; a finished run's resume point is
dropped. A checkpoint (or resume point) trained with another Overcooked-Large start than the
sweep asks for (``env.kwargs.unchopped_start``) is refused before anything starts.

    python benchmarks/reproduce.py boxpushing --jobs 2
    python benchmarks/reproduce.py overcooked7 --seeds 0 --envs ovcA7 --jobs 1
    python benchmarks/reproduce.py overcooked_large_unchopped --envs ovcA11_N6 --seeds 0 --cores 1
    python benchmarks/reproduce.py overcooked_large_unchopped --save-resume-points
    python benchmarks/reproduce.py ablations --report-only
    python benchmarks/reproduce.py --list
"""

from __future__ import annotations

import argparse
import dataclasses
import gzip
import json
import os
import platform
import queue
import shlex
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from macmarl.rundir import CHECKPOINT, read_status, recorded_curve, run_state

ROOT = Path(__file__).resolve().parents[2]
RESULTS = ROOT / "benchmarks" / "results"
REFERENCE = ROOT / "benchmarks" / "reference"
INTERRUPTED = 130  # a run stopped by Ctrl-C exits 130 (SIGTERM: 143) after writing its checkpoint
INTERRUPTED_CODES = (130, 143)
REFUSED = 2  # nothing started: a run's checkpoint does not fit the sweep

BP = ("bp6", "bp8", "bp10")
BP_MICRO = ("bp6_micro", "bp8_micro", "bp10_micro")
OVC7 = ("ovcA7", "ovcB7", "ovcC7", "ovcAR7", "ovcBR7", "ovcCR7")
OVC11 = ("ovcA11_N6", "ovcB11_N6", "ovcC11_N6")
OVC11_RAND = ("ovcAR11_N6", "ovcBR11_N6", "ovcCR11_N6")
PADDED = ("acac", "mac_niacc", "mac_iaicc")


@dataclass(frozen=True)
class Experiment:
    """A named grid of runs; ``grid`` is a tuple of (envs, algorithms) blocks; ``overrides`` go to every run."""

    name: str
    description: str
    grid: tuple[tuple[tuple[str, ...], tuple[str, ...]], ...]
    seeds: tuple[int, ...] = (0, 1, 2, 3, 4)
    overrides: tuple[str, ...] = ()
    # Per-block overrides (same length as ``grid``, after ``overrides``) and per-block seeds.
    block_overrides: tuple[tuple[str, ...], ...] = ()
    block_seeds: tuple[tuple[int, ...] | None, ...] = ()
    # "seed": seed-major over the whole grid (an interrupted sweep has covered every cell with its
    # first seeds); "block": block by block, seed-major inside each (a campaign's priority order).
    order: str = "seed"

    def runs(self, seeds: tuple[int, ...], envs: set[str] | None, algos: set[str] | None) -> list[tuple[str, str, int]]:
        def keep(env: str, algo: str) -> bool:
            return not (envs and env not in envs) and not (algos and algo not in algos)

        def block_seeds(b: int) -> tuple[int, ...]:
            own = self.block_seeds[b] if b < len(self.block_seeds) else None
            return tuple(s for s in seeds if own is None or s in own)

        blocks = list(enumerate(self.grid))
        if self.order == "block":
            return [(env, algo, seed) for b, (env_names, algo_names) in blocks for seed in block_seeds(b)
                    for env in env_names for algo in algo_names if keep(env, algo)]
        return [(env, algo, seed) for seed in seeds for b, (env_names, algo_names) in blocks
                if seed in block_seeds(b) for env in env_names for algo in algo_names if keep(env, algo)]

    def overrides_for(self, env: str, algo: str) -> tuple[str, ...]:
        """The experiment's overrides, then those of the first block that holds (env, algo)."""
        for b, (env_names, algo_names) in enumerate(self.grid):
            if env in env_names and algo in algo_names:
                extra = self.block_overrides[b] if b < len(self.block_overrides) else ()
                return (*self.overrides, *extra)
        return self.overrides


EXPERIMENTS = {
    e.name: e
    for e in (
        Experiment(
            "boxpushing",
            "Figure 7 (top): BoxPushing 6/8/10, ACAC vs Vanilla vs padding baselines, and the micro baselines",
            ((BP, ("acac", "acac_vanilla", "mac_niacc", "mac_iaicc")),
             (BP_MICRO, ("acac", "acac_vanilla", "mac_niacc", "mac_iaicc", "mappo"))),
        ),
        Experiment(
            "ablations",
            "Figure 9: ACAC-Duplicate and ACAC with micro-level GAE (BoxPushing; Overcooked 7x7 with --envs)",
            ((BP, ("acac_duplicate", "acac_micro_gae")),
             (OVC7, ("acac_duplicate", "acac_micro_gae", "acac_no_te", "acac_no_sa"))),
        ),
        Experiment(
            "overcooked7",
            "Figure 7 (middle, bottom): Overcooked 7x7 A/B/C and -Rand, ACAC vs padding baselines",
            ((OVC7, PADDED),),
        ),
        Experiment(
            "overcooked_large_unchopped",
            "Figure 8: Overcooked-Large (11x11, 6 agents) and -Rand as the paper ran it (ingredients start unchopped)",
            ((OVC11 + OVC11_RAND, PADDED),),
        ),
        Experiment(
            "escape",
            "Beyond the paper: acac_advnorm_ent (standardised advantages + entropy 0.01) on BoxPushing, 10 seeds",
            ((BP, ("acac_advnorm_ent",)),),
            seeds=tuple(range(10)),
        ),
        Experiment(
            "overcooked_claim",
            "Issue 22: the paper's Overcooked claim at 10M steps: ACAC vs Mac-NIACC vs Mac-IAICC on ovcCR7/ovcAR7, "
            "ACAC on ovcA11_N6 (unchopped), the ovcA7 control",
            ((("ovcCR7", "ovcAR7"), PADDED),
             (("ovcA11_N6",), ("acac",)),
             (("ovcA7",), ("mac_niacc", "mac_iaicc"))),
            seeds=(0, 1, 2),
            overrides=("total_timesteps=10000000",),
            # bf16 where the CPU has bf16 units (the benchmark's recommendation, checked when the run
            # starts); the Large block stays fp32, the precision its committed seed-0 resume point has.
            block_overrides=(("train.precision=bf16",), (), ("train.precision=bf16",)),
            block_seeds=(None, None, (0,)),
            order="block",
        ),
        Experiment(
            "overcooked_large",
            "Overcooked-Large with the released code's start (quirk Q1: ingredients start flagged chopped)",
            ((OVC11, PADDED),),
            overrides=("env.kwargs.unchopped_start=false",),
        ),
    )
}


def run_dir(experiment: str, env: str, algo: str, seed: int) -> Path:
    """Relative to the repository root (the runs' working directory)."""
    return (RESULTS / experiment / "runs" / algo / env / f"seed{seed}").relative_to(ROOT)


def resume_point(experiment: str, env: str, algo: str, seed: int) -> Path:
    """Where the tracked, gzipped copy of an unfinished run's last checkpoint lives."""
    return RESULTS / experiment / "resume" / algo / env / f"seed{seed}.pt.gz"


def train_command(env: str, algo: str, seed: int, path: Path, state: str, extra: list[str]) -> list[str]:
    cmd = ["python", "-m", "macmarl.train", f"env={env}", f"algo={algo}", f"seed={seed}",
           "experiment=paper", "logger=disabled", "logger.progress=lines", f"run_dir={path}"]
    cmd.append("resume=true" if state == "resumable" else "overwrite=true")
    return cmd + extra


# ----------------------------------------------------------------------------- resume points
def save_resume_point(run: Path, point: Path) -> str:
    """Copy ``run``'s checkpoint to ``point`` (gzip, byte-stable) if unfinished; drop it if finished.

    Returns what was done (a line for the log).
    """
    state = run_state(run)
    if state == "finished":
        if point.exists():
            point.unlink()
            return f"dropped {_rel(point)} (the run is finished)"
        return ""
    if state != "resumable":
        return ""
    tmp = point.with_name(point.name + ".tmp")
    point.parent.mkdir(parents=True, exist_ok=True)
    with open(run / CHECKPOINT, "rb") as src, open(tmp, "wb") as raw:
        with gzip.GzipFile(filename="", mode="wb", fileobj=raw, compresslevel=6, mtime=0) as out:
            shutil.copyfileobj(src, out, 1 << 20)
    os.replace(tmp, point)
    size = (run / CHECKPOINT).stat().st_size
    return (f"saved {_rel(point)} ({point.stat().st_size / 1e6:.1f} MB, checkpoint {size / 1e6:.1f} MB, "
            f"{read_status(run).get('timesteps', '?')} timesteps)")


def unpack_resume_point(point: Path, target: Path) -> None:
    """Unpack ``point`` into the checkpoint file ``target`` (atomically)."""
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = target.with_name(target.name + ".unpacking")
    with gzip.open(point, "rb") as src, open(tmp, "wb") as out:
        shutil.copyfileobj(src, out, 1 << 20)
    os.replace(tmp, target)


def _rel(path: Path) -> str:
    try:
        return str(path.relative_to(ROOT))
    except ValueError:
        return str(path)


# ----------------------------------------------------------------------------- checks before a sweep
def env_setting(env_config: dict[str, Any]) -> str | None:
    """The Overcooked-Large start a resolved ``env`` config runs (``None`` for other envs)."""
    if not str(env_config.get("name", "")).endswith("11_N6"):
        return None
    unchopped = bool((env_config.get("kwargs") or {}).get("unchopped_start", False))
    return ("unchopped_start=true (ingredients start unchopped, the paper's setting)" if unchopped
            else "unchopped_start=false (the released code's start, quirk Q1)")


def resume_refusal(checkpoint: Path, command: list[str], where: Path) -> str | None:
    """Why ``command`` must not resume from ``checkpoint`` (unreadable, or another Large start), or ``None``.

    The trainer checks every other setting itself when the run starts.
    """
    from macmarl.checkpoint import CheckpointError, read_checkpoint, saved_config
    from macmarl.train import compose_config
    from macmarl.trainer import plain_config

    from hydra.errors import HydraException

    overrides = [a for a in command[3:] if not a.startswith(("run_dir=", "resume=", "overwrite="))]
    try:
        wanted = env_setting(plain_config(compose_config(overrides))["env"])
    except HydraException as exc:
        reason = " ".join(str(exc).split())
        return f"{_rel(where)}: its command {' '.join(overrides)} does not compose ({reason})"
    try:
        trained = env_setting(saved_config(read_checkpoint(checkpoint)).get("env", {}))
    except CheckpointError as exc:
        return f"{_rel(where)}: {exc}"
    if wanted == trained:
        return None
    return (f"{_rel(where)}: its checkpoint was trained with {trained}, but this sweep runs {wanted}; refusing to "
            "resume it with another env setting: run the experiment that matches it, or move the run away")


def lost_curve(run: Path) -> bool:
    """A run with evaluations but no checkpoint: starting it again would replace its curve."""
    return run_state(run) == "fresh" and recorded_curve(run) is not None


# ----------------------------------------------------------------------------- running
CODE_PATHS = ("src", "conf", "benchmarks/*.py", "pyproject.toml")  # what a run imports or reads


def code_version() -> str:
    """``git describe`` of the code a run imports, ``+dirty`` if that code has local edits, or ``unknown``.

    Results written into ``benchmarks/results/`` during a sweep do not count as edits.
    """
    try:
        described = subprocess.run(["git", "describe", "--always"], cwd=ROOT, capture_output=True,
                                   text=True, timeout=10)
        edits = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--", *CODE_PATHS],
                               cwd=ROOT, capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    version = described.stdout.strip()
    if not version or described.returncode != 0:
        return "unknown"
    return version + ("+dirty" if edits.stdout.strip() else "")


def machine_info() -> dict[str, object]:
    cpu = platform.processor()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import torch

    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(),
            "torch": torch.__version__, "platform": platform.platform(), "code": code_version()}


def launch(cmd: list[str], path: Path, log: Path, core: int | None) -> tuple[int, float]:
    path = ROOT / path
    path.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, OMP_NUM_THREADS="1", MKL_NUM_THREADS="1", PYTHONUNBUFFERED="1")
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT / "src"), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    argv = [sys.executable, *cmd[1:]] if cmd[0] == "python" else cmd
    if core is not None:
        argv = ["taskset", "-c", str(core), *argv]
        cmd = ["taskset", "-c", str(core), *cmd]
    code = code_version()  # the checkout the run's process imports
    start = time.perf_counter()
    with open(path / "train.log", "a") as out:
        rc = subprocess.call(argv, stdout=out, stderr=subprocess.STDOUT, cwd=ROOT, env=env)
    wall = time.perf_counter() - start
    with open(log, "a") as f:
        f.write(json.dumps({"cmd": shlex.join(cmd), "rc": rc, "wall_s": round(wall, 1), "code": code,
                            "finished_at": time.strftime("%Y-%m-%d %H:%M:%S")}) + "\n")
    return rc, wall


def report(experiment: str) -> None:
    from macmarl.report import main as report_main

    runs = RESULTS / experiment / "runs"
    if not runs.exists():
        print(f"{experiment}: no runs yet under {runs}")
        return
    rel = lambda p: os.path.relpath(p)  # noqa: E731  (the written report names paths as the user typed them)
    report_main([rel(runs), "--out", rel(RESULTS / experiment / "report"),
                 "--paper-curves", rel(REFERENCE / "paper_curves.csv"),
                 "--paper-final", rel(REFERENCE / "paper_final_returns.csv")])


@dataclass(frozen=True)
class Todo:
    """One run of a sweep: its directory (relative to the repo), resume point and command."""

    path: Path
    point: Path
    cmd: list[str]


def plan_sweep(exp: Experiment, runs: list[tuple[str, str, int]], extra: list[str], restart_lost: bool,
               dry_run: bool) -> tuple[list[Todo], list[str]]:
    """The runs to do, restoring resume points where a checkpoint is missing (not in a dry run),
    and why the sweep must not start (empty when it may)."""
    todo, problems = [], []
    for env, algo, seed in runs:
        path = run_dir(exp.name, env, algo, seed)
        point = resume_point(exp.name, env, algo, seed)
        run = ROOT / path
        state = run_state(run)
        if state == "finished":
            continue
        if state == "fresh" and point.exists():
            state = "resumable"
            cmd = train_command(env, algo, seed, path, state, [*exp.overrides_for(env, algo), *extra])
            with tempfile.TemporaryDirectory() as tmp:  # checked before it goes into the run directory
                unpacked = Path(tmp) / "last.pt"
                unpack_resume_point(point, unpacked)
                refusal = resume_refusal(unpacked, cmd, run)
                if refusal:
                    problems.append(refusal)
                elif not dry_run:
                    unpack_resume_point(point, run / CHECKPOINT)
                    print(f"restored {_rel(run / CHECKPOINT)} from {_rel(point)}")
        else:
            cmd = train_command(env, algo, seed, path, state, [*exp.overrides_for(env, algo), *extra])
            refusal = resume_refusal(run / CHECKPOINT, cmd, run) if state == "resumable" else None
            if refusal:
                problems.append(refusal)
            elif state == "fresh" and lost_curve(run) and not restart_lost:
                problems.append(f"{path}: it has evaluations but neither a checkpoint nor a resume point, and "
                                "starting it again would replace its curve; pass --restart-lost to start it again")
        todo.append(Todo(path, point, cmd))
    return todo, problems


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="reproduce.py", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("experiment", nargs="?", choices=sorted(EXPERIMENTS))
    p.add_argument("--list", action="store_true", help="list the experiments and their runs")
    p.add_argument("--seeds", default=None, help="comma-separated seeds (default: the paper's 0-4)")
    p.add_argument("--envs", default=None, help="comma-separated env names to keep")
    p.add_argument("--algos", default=None, help="comma-separated algorithm names to keep")
    p.add_argument("--jobs", type=int, default=1, help="runs at once, each pinned to its own core")
    p.add_argument("--cores", default=None, help="comma-separated CPUs to pin runs to (sets --jobs)")
    p.add_argument("--dry-run", action="store_true", help="print what would run")
    p.add_argument("--report-only", action="store_true", help="only (re)build the report")
    p.add_argument("--save-resume-points", action="store_true",
                   help="copy each unfinished run's last checkpoint to results/<experiment>/resume/ and stop")
    p.add_argument("--restart-lost", action="store_true",
                   help="start again runs that have a curve but neither checkpoint nor resume point")
    p.add_argument("--tag", default=None,
                   help="write to results/<experiment>_<tag>/ (for runs with extra overrides)")
    p.add_argument("overrides", nargs="*", default=[], help="extra macmarl-train overrides (recorded)")
    args = p.parse_intermixed_args(argv)
    if args.overrides and not args.tag:
        p.error("extra overrides change the results: give them a --tag so they do not mix with the paper runs")
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    if args.list or args.experiment is None:
        for e in EXPERIMENTS.values():
            print(f"{e.name:27s} {len(e.runs(e.seeds, None, None)):4d} runs  {e.description}")
        return 0
    exp = EXPERIMENTS[args.experiment]
    if args.tag:
        exp = dataclasses.replace(exp, name=f"{exp.name}_{args.tag}")
    if args.report_only:
        report(exp.name)
        return 0
    seeds = tuple(int(s) for s in args.seeds.split(",")) if args.seeds else exp.seeds
    envs = set(args.envs.split(",")) if args.envs else None
    algos = set(args.algos.split(",")) if args.algos else None
    runs = exp.runs(seeds, envs, algos)
    if args.save_resume_points:
        for env, algo, seed in runs:
            done = save_resume_point(ROOT / run_dir(exp.name, env, algo, seed), resume_point(exp.name, env, algo, seed))
            if done:
                print(done)
        return 0
    todo, problems = plan_sweep(exp, runs, args.overrides, args.restart_lost, args.dry_run)
    if problems:
        for line in problems:
            print(f"refused: {line}", file=sys.stderr)
        return REFUSED
    print(f"{exp.name}: {len(todo)} runs to do")
    if args.dry_run:
        for item in todo:
            print(shlex.join(item.cmd))
        return 0
    return sweep(exp.name, todo, args.jobs, args.cores)


def sweep(name: str, todo: list[Todo], jobs: int, cores_arg: str | None) -> int:
    """Run ``todo`` on ``jobs`` cores (or the listed ``cores``); then the report."""
    out = RESULTS / name
    out.mkdir(parents=True, exist_ok=True)
    (out / "machine.json").write_text(json.dumps(machine_info(), indent=2) + "\n")
    log = out / "commands.jsonl"
    free_cores: queue.Queue[int | None] = queue.Queue()
    if cores_arg:
        cores: list[int | None] = [int(c) for c in cores_arg.split(",")]
        jobs = len(cores)
    else:
        cores = [i % (os.cpu_count() or 1) for i in range(jobs)] if jobs > 1 else [None]
    for core in cores:  # one core per concurrent run
        free_cores.put(core)

    stopping = threading.Event()  # Ctrl-C: the runs checkpoint and stop, and no new one starts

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
        print(f"[{'ok' if rc == 0 else f'rc={rc}'}] {item.path} in {wall:.0f} s", flush=True)
        done = save_resume_point(ROOT / item.path, item.point)  # a stopped run can go on elsewhere
        if done:
            print(done, flush=True)
        return rc

    with ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        futures = [pool.submit(work, item) for item in todo]
        try:
            codes = [f.result() for f in futures]
        except KeyboardInterrupt:  # the children got the same SIGINT and are checkpointing
            stopping.set()
            print("interrupted: waiting for the running runs to checkpoint; run the same command to resume",
                  flush=True)
            codes = [f.result() for f in futures]
    report(name)
    if stopping.is_set():
        return INTERRUPTED
    return 1 if any(rc != 0 for rc in codes) else 0
