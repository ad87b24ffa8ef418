"""Final returns of a sweep and their summary statistics per (env, algorithm).

Definitions (the paper's where it gives one):

* **final return** of one seed: the mean of its last ``last_frac`` (5%) of evaluations,
  at least one evaluation (``ceil(last_frac * n_evals)`` of them);
* **mean** and **standard error** ``std(ddof=1) / sqrt(n)`` over seeds (NaN for one seed);
* **IQM**: the interquartile mean over seeds, dropping ``floor(n / 4)`` seeds at each end
  (the middle 3 of 5 seeds; ``scipy.stats.trim_mean(x, 0.25)``);
* **IQM 95% CI**: percentile bootstrap over seeds, resampled with replacement, seeded per
  cell so a cell's interval does not depend on which other cells the sweep holds;
* **seeds solved**: seeds whose final return reaches the env's threshold. BoxPushing has an
  optimal return (the spec's table; threshold = optimum minus one step of crossing);
  every other env uses "within 10% of the best algorithm's mean final in this sweep" (on the
  same task: ``ovcA7`` and ``ovcA7_micro`` share their best).
"""

from __future__ import annotations

import math
import re
import zlib
from dataclasses import dataclass
from typing import Iterable, Mapping

import numpy as np

from macmarl.reporting.paper import MICRO_SUFFIX
from macmarl.reporting.runs import Run

# Solved thresholds of the envs with a known optimum; "_micro" variants share their env's.
SOLVED_THRESHOLDS: dict[str, float] = {"bp6": 299.3, "bp8": 299.1, "bp10": 298.8}
RELATIVE_SOLVED_FRACTION = 0.9


def natural_key(name: str) -> list[object]:
    """Sort key that puts bp8 before bp10 (numbers compared as numbers)."""
    return [int(part) if part.isdigit() else part for part in re.split(r"(\d+)", name)]


def _check_fraction(name: str, value: float, *, upper_open: bool = False) -> None:
    if not (0.0 < value < 1.0 if upper_open else 0.0 < value <= 1.0):
        bound = "(0, 1)" if upper_open else "(0, 1]"
        raise ValueError(f"{name} must lie in {bound}, got {value!r}")


def final_return(returns: Iterable[float], last_frac: float = 0.05) -> float:
    """Mean of the last ``ceil(last_frac * n)`` evaluations (at least one) of one seed."""
    _check_fraction("last_frac", last_frac)
    values = np.asarray(returns if isinstance(returns, np.ndarray) else list(returns), dtype=np.float64)
    if values.ndim != 1 or len(values) == 0:
        raise ValueError("final_return needs a non-empty 1-D sequence of evaluation returns")
    return float(values[-window_size(len(values), last_frac):].mean())


def window_size(n_evals: int, last_frac: float = 0.05) -> int:
    """How many of ``n_evals`` evaluations the final return averages: ``ceil(last_frac * n)``, >= 1."""
    # The small epsilon keeps 5% of 100 evaluations at 5 despite 0.05 * 100 = 5.000000000000001.
    return max(1, math.ceil(last_frac * n_evals - 1e-9))


def final_returns(
    runs: Iterable[Run], last_frac: float = 0.05, *, include_unfinished: bool = False
) -> dict[tuple[str, str], dict[int, float]]:
    """``{(env, algo): {seed: final return}}`` over the usable runs.

    Every (env, algo) of an identified run gets a cell, also when none of its runs is usable,
    so a cell whose seeds all failed still shows up (with no seeds) instead of vanishing.
    Only finished runs count unless ``include_unfinished`` (then any run with evaluations
    that is not a superseded duplicate).
    """
    _check_fraction("last_frac", last_frac)
    cells: dict[tuple[str, str], dict[int, float]] = {}
    for run in runs:
        if not run.stands_for_seed:
            continue
        cell = cells.setdefault(run.key, {})
        if run.usable(include_unfinished):
            cell[int(run.seed)] = final_return(run.returns, last_frac)  # type: ignore[arg-type]
    return cells


def _interquartile_means(samples: np.ndarray) -> np.ndarray:
    """The IQM of each row of ``samples [..., n]``: sorted, ``floor(n / 4)`` dropped at each end, averaged."""
    ordered = np.sort(samples, axis=-1)
    n = ordered.shape[-1]
    cut = n // 4
    return ordered[..., cut : n - cut].mean(axis=-1)


def iqm(values: Iterable[float]) -> float:
    """Interquartile mean: the mean after dropping ``floor(n / 4)`` values at each end."""
    samples = np.asarray(list(values), dtype=np.float64)
    if len(samples) == 0:
        raise ValueError("iqm needs at least one value")
    return float(_interquartile_means(samples))


def bootstrap_iqm_ci(
    values: Iterable[float],
    *,
    n_boot: int = 2000,
    confidence: float = 0.95,
    rng: np.random.Generator | None = None,
) -> tuple[float, float]:
    """Percentile bootstrap confidence interval of the IQM, resampling ``values`` with replacement."""
    samples = np.asarray(list(values), dtype=np.float64)
    if len(samples) == 0:
        raise ValueError("bootstrap_iqm_ci needs at least one value")
    if int(n_boot) < 1:
        raise ValueError(f"n_boot must be >= 1, got {n_boot!r}")
    _check_fraction("confidence", confidence, upper_open=True)
    rng = np.random.default_rng(0) if rng is None else rng
    n = len(samples)
    iqms = _interquartile_means(samples[rng.integers(0, n, size=(int(n_boot), n))])
    tail = (1.0 - confidence) / 2.0
    low, high = np.quantile(iqms, [tail, 1.0 - tail])
    return float(low), float(high)


@dataclass(frozen=True)
class CellSummary:
    """The final-return statistics of one (env, algorithm) over its seeds."""

    env: str
    algo: str
    seeds: tuple[int, ...]
    finals: tuple[float, ...]  # final return per seed, in the order of ``seeds``
    mean: float
    se: float
    iqm: float
    iqm_ci_low: float
    iqm_ci_high: float
    seeds_solved: int
    solved_threshold: float
    solved_rule: str

    @property
    def n_seeds(self) -> int:
        return len(self.seeds)


def solved_rule(env: str, means: Mapping[tuple[str, str], float]) -> tuple[float, str]:
    """(threshold, how it was chosen) for ``env``; ``means`` (mean final per (env, algo) of
    the sweep) feed the relative rule. A micro env is the same task as its macro env, so the
    best algorithm is looked for in both."""
    task = env.removesuffix(MICRO_SUFFIX)
    if task in SOLVED_THRESHOLDS:
        threshold = SOLVED_THRESHOLDS[task]
        return threshold, f">= {threshold:g} (near-optimal return of {task})"
    in_task = {key: m for key, m in means.items() if key[0].removesuffix(MICRO_SUFFIX) == task and np.isfinite(m)}
    if not in_task:
        return math.nan, "no threshold: no algorithm has a final return on this task"
    best_env, best_algo = max(in_task, key=in_task.__getitem__)
    best = in_task[(best_env, best_algo)]
    # 90% of the best for a positive best; for a negative best "10% worse" is best - 0.1|best|.
    threshold = best - (1.0 - RELATIVE_SOLVED_FRACTION) * abs(best)
    where = "" if best_env == env else f" on {best_env}"
    return threshold, (
        f">= {threshold:.2f} (no known optimum: {RELATIVE_SOLVED_FRACTION:.0%} of the best "
        f"algorithm's mean final, {best_algo}{where} {best:.2f})"
    )


def summarise_cell(
    env: str, algo: str, cell: Mapping[int, float], threshold: float, rule: str,
    *, n_boot: int, confidence: float, rng: np.random.Generator,
) -> CellSummary:
    """The statistics of one (env, algo) from its ``{seed: final}``; NaN when it has no seed."""
    seeds = tuple(sorted(cell))
    values = np.array([cell[s] for s in seeds], dtype=np.float64)
    if not len(values):
        return CellSummary(env, algo, (), (), *(math.nan,) * 5, 0, threshold, rule)
    low, high = bootstrap_iqm_ci(values, n_boot=n_boot, confidence=confidence, rng=rng)
    se = float(values.std(ddof=1) / math.sqrt(len(values))) if len(values) > 1 else math.nan
    # A tiny tolerance: a final of 299.3 logged as 299.29999999 still counts as solved.
    solved = int((values >= threshold - 1e-9).sum()) if np.isfinite(threshold) else 0
    return CellSummary(
        env, algo, seeds, tuple(float(v) for v in values),
        float(values.mean()), se, iqm(values), low, high, solved, threshold, rule,
    )


def _cell_rng(seed: int, env: str, algo: str) -> np.random.Generator:
    return np.random.default_rng([int(seed), zlib.crc32(f"{env}/{algo}".encode())])


def aggregate(
    finals: Mapping[tuple[str, str], Mapping[int, float]],
    *,
    n_boot: int = 2000,
    confidence: float = 0.95,
    seed: int = 0,
) -> list[CellSummary]:
    """One :class:`CellSummary` per (env, algo) of ``finals``, sorted by env then algorithm
    (numbers in names compared as numbers: bp8 before bp10)."""
    means = {key: float(np.mean(list(cell.values()))) for key, cell in finals.items() if cell}
    summaries = []
    for env, algo in sorted(finals, key=lambda key: (natural_key(key[0]), natural_key(key[1]))):
        threshold, rule = solved_rule(env, means)
        summaries.append(
            summarise_cell(env, algo, finals[(env, algo)], threshold, rule,
                           n_boot=n_boot, confidence=confidence, rng=_cell_rng(seed, env, algo))
        )
    return summaries
