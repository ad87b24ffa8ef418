"""The command line of the sweep (``macmarl-reproduce``): arguments, one-line refusals, and the steps."""

from __future__ import annotations

import argparse
import dataclasses
import shlex
import sys
from pathlib import Path
from typing import NoReturn

import macmarl.reproduction as package
from macmarl.reproduction.experiments import EXPERIMENTS, Experiment, grid_names
from macmarl.reproduction.layout import DEFAULT_RESULTS, Layout
from macmarl.reproduction.report import default_reference, reference_problem, report
from macmarl.reproduction.resume_points import save_resume_point
from macmarl.reproduction.sweep import plan_sweep, run_sweep

PROG = "macmarl-reproduce"
REFUSED = 2  # nothing started: a bad command line, or a run the trainer would refuse


class Refused(Exception):
    """A command line refused before anything starts; the message is one line."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line, like the trainer's refusals
        raise Refused(message)


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = _Parser(prog=PROG, description=package.__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("experiment", nargs="?", help="the experiment to run (--list names them)")
    p.add_argument("--list", action="store_true", help="list the experiments and their runs")
    p.add_argument("--results", type=Path, default=DEFAULT_RESULTS,
                   help="the results directory (default: benchmarks/results under the current directory)")
    p.add_argument("--reference", type=Path, default=None,
                   help="the paper's reference files (default: the checkout's benchmarks/reference)")
    p.add_argument("--no-report", action="store_true", help="run without building the report")
    p.add_argument("--seeds", default=None, help="comma-separated seeds (default: the experiment's)")
    p.add_argument("--envs", default=None, help="comma-separated env names to keep")
    p.add_argument("--algos", default=None, help="comma-separated algorithm names to keep")
    p.add_argument("--jobs", type=int, default=1, help="runs at once, each pinned to its own core")
    p.add_argument("--cores", default=None, help="comma-separated CPUs to pin runs to (sets --jobs)")
    p.add_argument("--dry-run", action="store_true", help="print what would run")
    p.add_argument("--report-only", action="store_true", help="only (re)build the report")
    p.add_argument("--save-resume-points", action="store_true",
                   help="copy each unfinished run's last checkpoint to <results>/<experiment>/resume/ and stop")
    p.add_argument("--restart-lost", action="store_true",
                   help="start again runs that have a curve but neither checkpoint nor resume point")
    p.add_argument("--tag", default=None,
                   help="write to <results>/<experiment>_<tag>/ (for runs with extra overrides)")
    p.add_argument("overrides", nargs="*", default=[], help="extra macmarl-train overrides (recorded)")
    args = p.parse_intermixed_args(argv)
    if args.experiment is not None and args.experiment not in EXPERIMENTS:
        p.error(f"no experiment {args.experiment!r}; choose one of {', '.join(EXPERIMENTS)} (--list describes them)")
    if args.overrides and not args.tag:
        p.error("extra overrides change the results: give them a --tag so they do not mix with the paper runs")
    if args.tag is not None and (not args.tag or "/" in args.tag or args.tag.startswith(".")):
        p.error(f"--tag {args.tag!r}: give a plain name (no '/', not starting with '.'), e.g. --tag clr3e-3")
    if args.jobs < 1:
        p.error(f"--jobs {args.jobs}: give at least 1")
    if args.cores is not None:
        cores = args.cores.split(",")
        if not all(c.isdigit() for c in cores):
            p.error(f"--cores {args.cores}: give comma-separated CPU numbers, e.g. --cores 0,1")
    return args


def _names(option: str, value: str | None, valid: list[str], experiment: str) -> set[str] | None:
    if value is None:
        return None
    names = [v for v in value.split(",") if v]
    unknown = [n for n in names if n not in valid]
    if unknown:
        raise Refused(f"{option} {','.join(unknown)}: not in {experiment}'s grid; choose from {', '.join(valid)}")
    return set(names)


def _seeds(value: str | None, exp: Experiment) -> tuple[int, ...]:
    if value is None:
        return exp.seeds
    try:
        return tuple(int(s) for s in value.split(","))
    except ValueError:
        raise Refused(f"--seeds {value}: give comma-separated integers, e.g. --seeds 0,1,2") from None


def main(argv: list[str] | None = None) -> int:
    """Run ``macmarl-reproduce <argv>``; returns the exit code (0, 1 a run failed or was skipped, 2 refused, 130)."""
    try:
        return _main(argv)
    except Refused as refused:
        print(f"{PROG}: {refused}", file=sys.stderr)
        return REFUSED


def _main(argv: list[str] | None) -> int:
    args = parse_args(argv)
    if args.list or args.experiment is None:
        for e in EXPERIMENTS.values():
            print(f"{e.name:27s} {len(e.runs(e.seeds, None, None)):4d} runs  {e.description}")
        return 0
    exp = EXPERIMENTS[args.experiment]
    valid_envs, valid_algos = grid_names(exp)
    envs = _names("--envs", args.envs, valid_envs, exp.name)
    algos = _names("--algos", args.algos, valid_algos, exp.name)
    seeds = _seeds(args.seeds, exp)
    if args.tag:
        exp = dataclasses.replace(exp, name=f"{exp.name}_{args.tag}")
    layout = Layout(args.results)
    reference = args.reference if args.reference is not None else default_reference()
    reports = not (args.no_report or args.dry_run or args.save_resume_points)
    problem = reference_problem(reference) if reports else None
    if problem:
        raise Refused(problem)
    if args.report_only:
        report(layout, exp.name, reference)
        return 0
    runs = exp.runs(seeds, envs, algos)
    if args.save_resume_points:
        for env, algo, seed in runs:
            done = save_resume_point(layout.run_dir(exp.name, env, algo, seed), layout.resume_point(exp.name, env, algo, seed))
            if done:
                print(done)
        return 0
    plan = plan_sweep(layout, exp, runs, args.overrides, args.restart_lost, args.dry_run)
    if plan.refusals:
        for line in plan.refusals:
            print(f"{PROG}: refused: {line}", file=sys.stderr)
        return REFUSED
    for line in plan.skipped:
        print(f"{PROG}: skipped: {line}", file=sys.stderr)
    print(f"{exp.name}: {len(plan.todo)} runs to do" + (f", {len(plan.skipped)} skipped" if plan.skipped else ""))
    if args.dry_run:
        for item in plan.todo:
            print(shlex.join(item.cmd))
        return 1 if plan.skipped else 0
    code = run_sweep(layout, exp.name, plan.todo, args.jobs, args.cores)
    if reports:
        report(layout, exp.name, reference)
    for line in plan.skipped:  # again at the end, where a long sweep's user looks
        print(f"{PROG}: skipped: {line}", file=sys.stderr)
    return code or (1 if plan.skipped else 0)
