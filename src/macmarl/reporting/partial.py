"""Unfinished runs beside the paper's seeds at the step they reached.

A run stopped before its budget (an interrupted 20M-step Overcooked run, say) has no final
return and stays out of the table, but it can still be set beside the paper at the same number
of timesteps. Ours is the final-return statistic taken where the run stands: the mean of its
last ``last_frac`` of evaluations. The paper's is each paper seed's curve interpolated at the
timesteps of those same evaluations and averaged, so both average the same window. Paper seeds
whose curve does not reach the window are left out (and counted).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable

import numpy as np

from macmarl.reporting.paper import PaperCurves, paper_key
from macmarl.reporting.runs import Run
from macmarl.reporting.stats import final_return, window_size


@dataclass(frozen=True)
class PartialComparison:
    """One unfinished run and the paper's seeds over the same window of timesteps."""

    run: Run
    window: tuple[float, float]  # first and last timesteps of the averaged evaluations
    ours: float
    paper: tuple[float, ...]  # one value per paper seed that reaches the window
    paper_seeds_short: int  # paper seeds whose curve ends before the window

    @property
    def paper_mean(self) -> float | None:
        return float(np.mean(self.paper)) if self.paper else None

    @property
    def paper_se(self) -> float | None:
        n = len(self.paper)
        return float(np.std(self.paper, ddof=1) / np.sqrt(n)) if n > 1 else (0.0 if n else None)

    def describe(self, with_paper: bool) -> str:
        run = self.run
        budget = f" of {run.total_timesteps / 1e6:g}M" if run.total_timesteps else ""
        head = f"{run.name} ({run.status}, {self.window[1] / 1e6:.2f}M{budget} timesteps): ours {self.ours:.2f}"
        if not with_paper:
            return head
        if not self.paper:
            return head + ("; paper: no curve for this env and algorithm" if not self.paper_seeds_short
                           else f"; paper: all {self.paper_seeds_short} seeds' curves end before this step")
        values = ", ".join(f"{v:.1f}" for v in sorted(self.paper))
        short = f"; {self.paper_seeds_short} paper seeds end earlier" if self.paper_seeds_short else ""
        return (f"{head} vs paper {self.paper_mean:.2f} ± {self.paper_se:.2f} over the same window "
                f"({len(self.paper)} seeds: {values}){short}")


def compare_unfinished(runs: Iterable[Run], paper_curves: PaperCurves | None,
                       last_frac: float = 0.05) -> list[PartialComparison]:
    """A comparison for every unfinished run that has evaluations and an identity."""
    out = []
    for run in runs:
        if not run.unfinished_with_curve:
            continue
        count = window_size(run.n_evals, last_frac)
        steps = np.asarray(run.timesteps[-count:], dtype=np.float64)
        paper, short = [], 0
        for t, y in ((paper_curves or {}).get(paper_key(*run.key)) or {}).values():
            if len(t) and t[-1] >= steps[-1]:
                paper.append(float(np.interp(steps, t, y).mean()))
            else:
                short += 1
        out.append(PartialComparison(run, (float(steps[0]), float(steps[-1])),
                                     final_return(run.returns, last_frac), tuple(paper), short))
    return out
