"""The paper's reference numbers (curves and final returns CSVs) and the names that link them to ours.

Both CSVs use the paper's names. Macro-action runs share our names (``bp8`` + ``acac``). The
micro-action runs are one env name in the paper with the algorithm suffixed (``bp8`` +
``acac_micro``, ``niacc_micro``, ``iaicc_micro``, ``mappo``), while we run them on the
``*_micro`` envs: :func:`paper_key` maps our (env, algo) to the paper's.
"""

from __future__ import annotations

import math

from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import numpy as np

from macmarl.reporting.csvio import read_columns

# Micro-env algorithms whose paper name is not simply "<algo>_micro".
_MICRO_NAMES = {"mac_niacc": "niacc_micro", "mac_iaicc": "iaicc_micro", "mappo": "mappo"}
MICRO_SUFFIX = "_micro"
# {(env, algorithm): {seed: (timesteps, eval_return)}}, as load_paper_curves returns it.
PaperCurves = Mapping[tuple[str, str], Mapping[int, tuple[np.ndarray, np.ndarray]]]


def paper_key(env: str, algo: str) -> tuple[str, str]:
    """The paper's (env, algorithm) names for our ``env`` and ``algo``."""
    if env.endswith(MICRO_SUFFIX):
        return env.removesuffix(MICRO_SUFFIX), _MICRO_NAMES.get(algo, algo + MICRO_SUFFIX)
    return env, algo


@dataclass(frozen=True)
class PaperFinal:
    """The paper's final return of one (env, algorithm): mean and standard error over seeds."""

    mean: float
    se: float
    seeds: int
    steps: float = math.nan  # the timesteps the paper's curves were logged to (``steps_logged``), if given


def load_paper_finals(path: str | Path) -> dict[tuple[str, str], PaperFinal]:
    """``{(env, algorithm): PaperFinal}`` from a CSV shaped like ``paper_final_returns.csv``."""
    table = read_columns(
        path,
        required_text=("env", "algorithm"),
        required_numeric=("seeds", "final_return_mean", "final_return_se"),
        optional_numeric=("steps_logged",),
    )
    if not len(table):
        raise ValueError(f"{path}: the paper's final-returns CSV has no rows")
    finals: dict[tuple[str, str], PaperFinal] = {}
    steps = table.numeric.get("steps_logged", np.full(len(table), np.nan))
    for env, algo, seeds, mean, se, logged in zip(
        table.text["env"],
        table.text["algorithm"],
        table.numeric["seeds"],
        table.numeric["final_return_mean"],
        table.numeric["final_return_se"],
        steps,
    ):
        if (env, algo) in finals:
            raise ValueError(f"{path}: more than one row for env={env} algorithm={algo}")
        finals[(env, algo)] = PaperFinal(float(mean), float(se), int(seeds), float(logged))
    return finals


def load_paper_curves(path: str | Path) -> dict[tuple[str, str], dict[int, tuple[np.ndarray, np.ndarray]]]:
    """``{(env, algorithm): {seed: (timesteps, eval_return)}}`` from a CSV shaped like
    ``paper_curves.csv``; each seed's points sorted by timesteps."""
    table = read_columns(
        path,
        required_text=("env", "algorithm"),
        required_numeric=("seed", "timesteps", "eval_return"),
    )
    if not len(table):
        raise ValueError(f"{path}: the paper's curves CSV has no rows")
    seeds = table.numeric["seed"].astype(np.int64)
    steps, returns = table.numeric["timesteps"], table.numeric["eval_return"]
    rows_of: dict[tuple[str, str, int], list[int]] = {}
    for i, key in enumerate(zip(table.text["env"], table.text["algorithm"], seeds.tolist())):
        rows_of.setdefault(key, []).append(i)
    curves: dict[tuple[str, str], dict[int, tuple[np.ndarray, np.ndarray]]] = {}
    for (env, algo, seed), rows in rows_of.items():
        index = np.asarray(rows)
        order = index[np.argsort(steps[index], kind="stable")]
        curves.setdefault((env, algo), {})[seed] = (steps[order], returns[order])
    return curves
