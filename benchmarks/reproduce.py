"""Run the paper's experiments resumably and report them beside the paper's numbers.

Each experiment is a grid of (env, algorithm, seed) runs of ``macmarl-train experiment=paper``.
Runs live in ``benchmarks/results/<experiment>/runs/<algo>/<env>/seed<k>/``; a finished run is
skipped, an interrupted one resumes from its checkpoint, so the same command can be re-run to
add seeds or to continue after a crash. Ctrl-C stops every running run at the end of its
iteration with a checkpoint and starts no new one. After the runs, ``macmarl-report`` aggregates the
directory with the paper's curves and final returns (``benchmarks/reference/``) into
``benchmarks/results/<experiment>/report/``. Every command and the machine are recorded
beside the results.

    python benchmarks/reproduce.py boxpushing --jobs 2
    python benchmarks/reproduce.py overcooked7 --seeds 0 --envs ovcA7 --jobs 1
    python benchmarks/reproduce.py ablations --report-only
    python benchmarks/reproduce.py --list
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import queue
import shlex
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
REFERENCE = ROOT / "benchmarks" / "reference"
INTERRUPTED = 130  # a run stopped by Ctrl-C exits 130 (SIGTERM: 143) after writing its checkpoint
INTERRUPTED_CODES = (130, 143)

BP = ("bp6", "bp8", "bp10")
BP_MICRO = ("bp6_micro", "bp8_micro", "bp10_micro")
OVC7 = ("ovcA7", "ovcB7", "ovcC7", "ovcAR7", "ovcBR7", "ovcCR7")


@dataclass(frozen=True)
class Experiment:
    """A named grid of runs; ``grid`` is a tuple of (envs, algorithms) blocks."""

    name: str
    description: str
    grid: tuple[tuple[tuple[str, ...], tuple[str, ...]], ...]
    seeds: tuple[int, ...] = (0, 1, 2, 3, 4)

    def runs(self, seeds: tuple[int, ...], envs: set[str] | None, algos: set[str] | None) -> list[tuple[str, str, int]]:
        # Seed-major order: an interrupted sweep has covered every cell with its first seeds.
        return [(env, algo, seed) for seed in seeds for env_names, algo_names in self.grid
                for env in env_names for algo in algo_names
                if not (envs and env not in envs) and not (algos and algo not in algos)]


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
            ((OVC7, ("acac", "mac_niacc", "mac_iaicc")),),
        ),
        Experiment(
            "overcooked_large",
            "Figure 8: Overcooked-Large (11x11, 6 agents)",
            ((("ovcA11_N6", "ovcB11_N6", "ovcC11_N6"), ("acac", "mac_niacc", "mac_iaicc")),),
        ),
    )
}


def run_dir(experiment: str, env: str, algo: str, seed: int) -> Path:
    """Relative to the repository root (the runs' working directory)."""
    return (RESULTS / experiment / "runs" / algo / env / f"seed{seed}").relative_to(ROOT)


def run_state(path: Path) -> str:
    """``finished``, ``resumable`` (has a checkpoint), ``fresh`` (nothing usable) ."""
    status = path / "status.json"
    if status.exists():
        try:
            if json.loads(status.read_text()).get("status") == "finished":
                return "finished"
        except json.JSONDecodeError:
            pass
    if any((path / "checkpoints").glob("*.pt")):
        return "resumable"
    return "fresh"


def train_command(env: str, algo: str, seed: int, path: Path, state: str, extra: list[str]) -> list[str]:
    cmd = ["python", "-m", "macmarl.train", f"env={env}", f"algo={algo}", f"seed={seed}",
           "experiment=paper", "logger=disabled", "logger.progress=lines", f"run_dir={path}"]
    cmd.append("resume=true" if state == "resumable" else "overwrite=true")
    return cmd + extra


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
    if str(ROOT / "src") not in sys.path:  # the runs get it through PYTHONPATH; the report runs in this process
        sys.path.insert(0, str(ROOT / "src"))
    from macmarl.report import main as report_main

    runs = RESULTS / experiment / "runs"
    if not runs.exists():
        print(f"{experiment}: no runs yet under {runs}")
        return
    rel = lambda p: os.path.relpath(p)  # noqa: E731  (the written report names paths as the user typed them)
    report_main([rel(runs), "--out", rel(RESULTS / experiment / "report"),
                 "--paper-curves", rel(REFERENCE / "paper_curves.csv"),
                 "--paper-final", rel(REFERENCE / "paper_final_returns.csv")])


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("experiment", nargs="?", choices=sorted(EXPERIMENTS))
    p.add_argument("--list", action="store_true", help="list the experiments and their runs")
    p.add_argument("--seeds", default=None, help="comma-separated seeds (default: the paper's 0-4)")
    p.add_argument("--envs", default=None, help="comma-separated env names to keep")
    p.add_argument("--algos", default=None, help="comma-separated algorithm names to keep")
    p.add_argument("--jobs", type=int, default=1, help="runs at once, each pinned to its own core")
    p.add_argument("--cores", default=None, help="comma-separated CPUs to pin runs to (sets --jobs)")
    p.add_argument("--dry-run", action="store_true", help="print what would run")
    p.add_argument("--report-only", action="store_true", help="only (re)build the report")
    p.add_argument("--tag", default=None,
                   help="write to results/<experiment>_<tag>/ (for runs with extra overrides)")
    p.add_argument("overrides", nargs="*", default=[], help="extra macmarl-train overrides (recorded)")
    args = p.parse_intermixed_args(argv)

    if args.list or args.experiment is None:
        for e in EXPERIMENTS.values():
            print(f"{e.name:18s} {len(e.runs(e.seeds, None, None)):4d} runs  {e.description}")
        return 0
    exp = EXPERIMENTS[args.experiment]
    if args.overrides and not args.tag:
        p.error("extra overrides change the results: give them a --tag so they do not mix with the paper runs")
    if args.tag:
        exp = dataclasses.replace(exp, name=f"{exp.name}_{args.tag}")
    if args.report_only:
        report(exp.name)
        return 0
    seeds = tuple(int(s) for s in args.seeds.split(",")) if args.seeds else exp.seeds
    envs = set(args.envs.split(",")) if args.envs else None
    algos = set(args.algos.split(",")) if args.algos else None
    todo = []
    for env, algo, seed in exp.runs(seeds, envs, algos):
        path = run_dir(exp.name, env, algo, seed)
        state = run_state(ROOT / path)
        if state != "finished":
            todo.append((path, train_command(env, algo, seed, path, state, args.overrides)))
    print(f"{exp.name}: {len(todo)} runs to do")
    if args.dry_run:
        for _, cmd in todo:
            print(shlex.join(cmd))
        return 0
    out = RESULTS / exp.name
    out.mkdir(parents=True, exist_ok=True)
    (out / "machine.json").write_text(json.dumps(machine_info(), indent=2) + "\n")
    log = out / "commands.jsonl"
    free_cores: queue.Queue[int | None] = queue.Queue()
    if args.cores:
        cores = [int(c) for c in args.cores.split(",")]
        args.jobs = len(cores)
    else:
        cores = [i % (os.cpu_count() or 1) for i in range(args.jobs)] if args.jobs > 1 else [None]
    for core in cores:  # one core per concurrent run
        free_cores.put(core)

    stopping = threading.Event()  # Ctrl-C: the runs checkpoint and stop, and no new one starts

    def work(item: tuple[Path, list[str]]) -> int:
        path, cmd = item
        core = free_cores.get()
        try:
            if stopping.is_set():
                return INTERRUPTED
            rc, wall = launch(cmd, path, log, core)
        finally:
            free_cores.put(core)
        if rc in INTERRUPTED_CODES:
            stopping.set()
        print(f"[{'ok' if rc == 0 else f'rc={rc}'}] {path} in {wall:.0f} s", flush=True)
        return rc

    with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        futures = [pool.submit(work, item) for item in todo]
        try:
            codes = [f.result() for f in futures]
        except KeyboardInterrupt:  # the children got the same SIGINT and are checkpointing
            stopping.set()
            print("interrupted: waiting for the running runs to checkpoint; run the same command to resume",
                  flush=True)
            codes = [f.result() for f in futures]
    report(exp.name)
    if stopping.is_set():
        return INTERRUPTED
    return 1 if any(rc != 0 for rc in codes) else 0


if __name__ == "__main__":
    sys.exit(main())
