"""Sweep reporting: read run directories, aggregate final returns, plot learning curves.

The pieces, one job each:

* :mod:`~macmarl.reporting.csvio`: the one numeric-CSV reader every loader uses;
* :mod:`~macmarl.reporting.runs`: find and load the run directories of a sweep;
* :mod:`~macmarl.reporting.stats`: final returns, mean / SE / IQM with bootstrap CI, solved counts;
* :mod:`~macmarl.reporting.paper`: the paper's reference CSVs and the name mapping to ours;
* :mod:`~macmarl.reporting.curves`: per-seed curves onto a common timesteps grid;
* :mod:`~macmarl.reporting.partial`: unfinished runs beside the paper at the timesteps they reached;
* :mod:`~macmarl.reporting.plots`: the learning-curve PNG;
* :mod:`~macmarl.reporting.tables`: the final-returns table as text, CSV and Markdown.

``macmarl.report`` is the command line (``macmarl-report``) on top of these.
"""

from macmarl.reporting.curves import MeanCurve, mean_curve
from macmarl.reporting.paper import load_paper_curves, load_paper_finals, paper_key
from macmarl.reporting.plots import plot_curves
from macmarl.reporting.runs import Run, load_runs
from macmarl.reporting.stats import (
    SOLVED_THRESHOLDS,
    CellSummary,
    aggregate,
    bootstrap_iqm_ci,
    final_return,
    final_returns,
    iqm,
)

__all__ = [
    "SOLVED_THRESHOLDS",
    "CellSummary",
    "MeanCurve",
    "Run",
    "aggregate",
    "bootstrap_iqm_ci",
    "final_return",
    "final_returns",
    "iqm",
    "load_paper_curves",
    "load_paper_finals",
    "load_runs",
    "mean_curve",
    "paper_key",
    "plot_curves",
]
