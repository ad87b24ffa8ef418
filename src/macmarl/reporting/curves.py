"""Per-seed learning curves onto one common timesteps grid: mean and standard error over seeds.

Seeds evaluate at different timesteps (the count of completed training micro-steps varies),
so each seed is linearly interpolated onto a shared grid first. The grid spans only the range
that every seed covers, so nothing is extrapolated. The paper's plotting code is unknown; this
is the reproduction its spec suggests (section 10), and the report labels it as an assumption.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable

import numpy as np

DEFAULT_GRID_POINTS = 200


@dataclass(frozen=True)
class MeanCurve:
    """Mean and standard error over ``n_seeds`` seeds on the grid ``timesteps``."""

    timesteps: np.ndarray
    mean: np.ndarray
    se: np.ndarray  # zeros for a single seed
    n_seeds: int


def common_grid(timesteps: Iterable[np.ndarray], grid_points: int = DEFAULT_GRID_POINTS) -> np.ndarray:
    """``grid_points`` even timesteps over the range that every (sorted, non-empty) ``timesteps`` covers;
    the one shared end point when they do not overlap (a seed with one point, or disjoint seeds)."""
    timesteps = list(timesteps)
    start = max(t[0] for t in timesteps)
    stop = min(t[-1] for t in timesteps)
    return np.array([stop]) if stop <= start else np.linspace(start, stop, int(grid_points))


def mean_curve(
    seed_curves: Iterable[tuple[np.ndarray, np.ndarray]], grid_points: int = DEFAULT_GRID_POINTS
) -> MeanCurve | None:
    """The mean curve of ``(timesteps, returns)`` pairs, or None when no seed has a point."""
    if int(grid_points) < 2:
        raise ValueError(f"grid_points must be >= 2, got {grid_points!r}")
    curves = [(np.asarray(t, dtype=np.float64), np.asarray(y, dtype=np.float64)) for t, y in seed_curves]
    curves = [(t, y) for t, y in curves if len(t)]
    if not curves:
        return None
    for t, y in curves:
        if t.shape != y.shape or t.ndim != 1:
            raise ValueError("each seed curve needs 1-D timesteps and returns of the same length")
        if np.any(np.diff(t) < 0):
            raise ValueError("each seed curve's timesteps must be sorted (non-decreasing)")
    grid = common_grid([t for t, _ in curves], grid_points)
    values = np.stack([np.interp(grid, t, y) for t, y in curves])
    n = len(curves)
    se = values.std(axis=0, ddof=1) / np.sqrt(n) if n > 1 else np.zeros(len(grid))
    return MeanCurve(timesteps=grid, mean=values.mean(axis=0), se=se, n_seeds=n)
