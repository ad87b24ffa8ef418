"""A sweep in the raw-data JSON layout that instadeepai/marl-eval reads (``macmarl-report --format marl-eval``).

marl-eval's layout (its README, "Data Structure for Raw Experiment data")::

    {environment_name: {task_name: {algorithm_name: {run: {
        "step_0": {"step_count": int, "return": [float]}, ..., "step_{k-1}": {...},
        "absolute_metrics": {"return": [float]}}}}}}

Mapping: environment = the env family (``boxpushing``, ``overcooked``; ``macmarl`` for any
other; ``_micro`` appended for primitive-action envs, which have their own algorithms: marl-eval
wants the same algorithms on every task of an environment), task = the macmarl env name, algorithm = the algo name, run = ``seed_<k>``. marl-eval
needs the same number of logging steps in every run of an environment, while our seeds
evaluate at timesteps that differ a little, so each task's runs are interpolated linearly onto
``grid_points`` common timesteps over the range every run of that task covers (as the
learning curves of the report; nothing is extrapolated). ``step_count`` is the paper's counted
timesteps; each step's ``return`` is a one-element list (the evaluation's mean return: a
metric computed over several episodes, which marl-eval accepts). ``absolute_metrics`` holds the
seed's final return as the report defines it (mean of its last 5% of evaluations): macmarl
keeps no separate best-policy evaluation per run, which marl-eval's absolute metric would be.
Only runs the report uses (finished ones, unless ``include_unfinished``) are exported.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Iterable

import numpy as np

from macmarl.reporting.curves import common_grid
from macmarl.reporting.paper import MICRO_SUFFIX
from macmarl.reporting.runs import Run
from macmarl.reporting.stats import final_return, natural_key

METRIC = "return"
FAMILIES = (("bp", "boxpushing"), ("ovc", "overcooked"))


def family(env: str) -> str:
    """marl-eval's environment name for a macmarl env (``bp10`` -> ``boxpushing``, ``bp10_micro`` ->
    ``boxpushing_micro``)."""
    name = next((name for prefix, name in FAMILIES if env.startswith(prefix)), "macmarl")
    return name + MICRO_SUFFIX if env.endswith(MICRO_SUFFIX) else name


def marl_eval_data(runs: Iterable[Run], *, grid_points: int = 100, last_frac: float = 0.05,
                   include_unfinished: bool = False) -> dict:
    """The marl-eval raw-data dict of ``runs`` (see the module docstring)."""
    if int(grid_points) < 2:
        raise ValueError(f"grid_points must be >= 2, got {grid_points!r}")
    by_task: dict[str, list[Run]] = {}
    for run in runs:
        if run.stands_for_seed and run.usable(include_unfinished):
            by_task.setdefault(str(run.env), []).append(run)
    data: dict = {}
    for task in sorted(by_task, key=natural_key):
        task_runs = sorted(by_task[task], key=lambda r: (natural_key(str(r.algo)), int(r.seed)))  # type: ignore[arg-type]
        grid = common_grid([r.timesteps for r in task_runs], grid_points)
        algos = data.setdefault(family(task), {}).setdefault(task, {})
        for run in task_runs:
            values = np.interp(grid, run.timesteps, run.returns)
            steps = {f"step_{k}": {"step_count": int(round(t)), METRIC: [float(v)]}
                     for k, (t, v) in enumerate(zip(grid, values))}
            steps["absolute_metrics"] = {METRIC: [final_return(run.returns, last_frac)]}
            algos.setdefault(str(run.algo), {})[f"seed_{run.seed}"] = steps
    return data


def write_marl_eval(runs: Iterable[Run], path: Path, **kwargs: object) -> Path:
    """Write :func:`marl_eval_data` as JSON to ``path``."""
    path.write_text(json.dumps(marl_eval_data(runs, **kwargs), indent=1) + "\n", encoding="utf-8")  # type: ignore[arg-type]
    return path
