"""The learning-curve figure of a sweep: one panel per env, one line per algorithm.

Our curves are solid lines (mean over seeds) with a shaded band of one standard error; the
paper's, when given, are dashed lines of the same colour. Runs that have not finished (and so
are not in the table) are dotted, so a long run stopped early is still seen beside the paper.
Colours follow the algorithm, the same in every panel. Rendering uses matplotlib's Agg backend (no display needed).
"""

from __future__ import annotations

import math
import textwrap
from pathlib import Path
from typing import Iterable

import numpy as np

from macmarl.reporting.curves import DEFAULT_GRID_POINTS, mean_curve
from macmarl.reporting.paper import PaperCurves, paper_key
from macmarl.reporting.runs import Run
from macmarl.reporting.stats import natural_key


def plot_curves(
    runs: Iterable[Run],
    out_path: str | Path,
    *,
    paper_curves: PaperCurves | None = None,
    include_unfinished: bool = False,
    grid_points: int = DEFAULT_GRID_POINTS,
) -> Path | None:
    """Write the learning-curve PNG to ``out_path``; None (nothing written) without any curve."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    by_cell: dict[tuple[str, str], list[tuple[np.ndarray, np.ndarray]]] = {}
    unfinished: dict[tuple[str, str], list[tuple[np.ndarray, np.ndarray]]] = {}
    for run in runs:
        if run.usable(include_unfinished):
            by_cell.setdefault(run.key, []).append((run.timesteps, run.returns))
        elif run.unfinished_with_curve:
            unfinished.setdefault(run.key, []).append((run.timesteps, run.returns))
    if not by_cell and not unfinished:
        return None
    cells = set(by_cell) | set(unfinished)
    envs = sorted({env for env, _ in cells}, key=natural_key)
    algos = sorted({algo for _, algo in cells}, key=natural_key)
    palette = plt.get_cmap("tab10" if len(algos) <= 10 else "tab20")
    colours = {algo: palette(i % palette.N) for i, algo in enumerate(algos)}

    ncols = min(3, len(envs))
    nrows = math.ceil(len(envs) / ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(5.0 * ncols, 3.6 * nrows), squeeze=False)
    for ax, env in zip(axes.flat, envs):
        for algo in algos:
            if (env, algo) not in cells:
                continue
            colour = colours[algo]
            ours = mean_curve(by_cell[(env, algo)], grid_points) if (env, algo) in by_cell else None
            partial = unfinished.get((env, algo), [])
            for i, (t, y) in enumerate(partial):  # each unfinished seed on its own
                label = f"{algo} (unfinished, n={len(partial)})" if i == 0 else None
                ax.plot(t, y, color=colour, lw=1.0, ls=":", label=label)
            if ours is not None:
                label = f"{algo} (n={ours.n_seeds})"
                marker = "o" if len(ours.timesteps) == 1 else None  # a lone point would be invisible
                ax.plot(ours.timesteps, ours.mean, color=colour, lw=1.6, label=label, marker=marker)
                band = (ours.mean - ours.se, ours.mean + ours.se)
                ax.fill_between(ours.timesteps, *band, color=colour, alpha=0.2, lw=0)
            reference = (paper_curves or {}).get(paper_key(env, algo))
            if reference:
                theirs = mean_curve(reference.values(), grid_points)
                if theirs is not None:
                    ax.plot(theirs.timesteps, theirs.mean, color=colour, lw=1.2, ls="--", label=f"{algo} (paper)")
        ax.set_title(env)
        ax.set_xlabel("timesteps")
        ax.set_ylabel("eval return")
        ax.grid(alpha=0.3)
        ax.legend(fontsize="x-small", loc="best")
    for ax in list(axes.flat)[len(envs) :]:
        ax.set_visible(False)
    caption = "solid: mean over seeds, shaded: standard error"
    caption += "; dashed: paper" if paper_curves else ""
    caption += "; dotted: unfinished runs (not in the table)" if unfinished else ""
    lines = textwrap.wrap(caption, width=70 * ncols)  # one narrow panel: the caption on two lines
    fig.suptitle("\n".join(lines), fontsize="small")
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 1.0 - 0.04 * len(lines) / nrows))
    out_path = Path(out_path)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_path, dpi=110)
    plt.close(fig)
    return out_path
