"""Our seeds beside the paper's at fixed timesteps (milestones), and the claim each env tests.

The paper's claim on Overcooked is comparative: ACAC learns where the padding baselines
(Mac-NIACC, Mac-IAICC) do not. It shows early on some maps (ovcCR7, ovcAR7 at 10M steps) and
later on others. A campaign that cannot run the paper's full 20-40M budgets compares at
milestones instead: each seed's curve, ours and the paper's alike, is linearly interpolated
at the milestone (``np.interp`` over its evaluation points), then the seeds are summarised
(mean, standard error, min, max). A seed whose curve does not reach a milestone is left out
of that milestone and counted (``short``). Unfinished runs count up to the step they reached.

:func:`milestone_rows` gives the table, :func:`claim_lines` one sentence per env (is ACAC
above both baselines on every seed pair, at the last milestone all runs reach, for the paper
and for us), :func:`plot_milestone_env` one figure per env: our seeds as lines over the
paper's seed band (min-max) per algorithm.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from macmarl.reporting.paper import PaperCurves, paper_key
from macmarl.reporting.runs import UNUSABLE_STATUSES, Run
from macmarl.reporting.stats import natural_key

CLAIM_ALGO = "acac"
BASELINES = ("mac_niacc", "mac_iaicc")
LABELS = {"acac": "ACAC", "mac_niacc": "Mac-NIACC", "mac_iaicc": "Mac-IAICC"}


@dataclass(frozen=True)
class SeedValues:
    """One cell's seeds interpolated at one milestone."""

    values: tuple[float, ...]  # one per seed that reaches the milestone, in seed order
    seeds: tuple[int, ...]
    short: int  # seeds whose curve ends before the milestone

    @property
    def n(self) -> int:
        return len(self.values)

    def mean(self) -> float | None:
        return float(np.mean(self.values)) if self.values else None

    def se(self) -> float | None:
        if not self.values:
            return None
        return float(np.std(self.values, ddof=1) / np.sqrt(self.n)) if self.n > 1 else 0.0

    def text(self) -> str:
        """``mean ± SE [min, max] (n)``, or ``-`` without a seed."""
        if not self.values:
            return "-" if not self.short else f"- ({self.short} short)"
        short = f", {self.short} short" if self.short else ""
        if self.n == 1:
            return f"{self.values[0]:.1f} (n=1{short})"
        return (f"{self.mean():.1f} ± {self.se():.1f} [{min(self.values):.0f}, {max(self.values):.0f}] "
                f"(n={self.n}{short})")


def at_milestone(curves: Mapping[int, tuple[np.ndarray, np.ndarray]], step: float) -> SeedValues:
    """Each seed's curve interpolated at ``step``; seeds that do not reach it are counted short."""
    values, seeds, short = [], [], 0
    for seed in sorted(curves):
        steps, returns = curves[seed]
        if len(steps) == 0 or steps[-1] < step or steps[0] > step:
            short += 1
            continue
        values.append(float(np.interp(step, steps, returns)))
        seeds.append(int(seed))
    return SeedValues(tuple(values), tuple(seeds), short)


def our_curves(runs: Iterable[Run]) -> dict[tuple[str, str], dict[int, tuple[np.ndarray, np.ndarray]]]:
    """``{(env, algo): {seed: (timesteps, returns)}}`` of every run with a curve (finished or not)."""
    curves: dict[tuple[str, str], dict[int, tuple[np.ndarray, np.ndarray]]] = {}
    for run in runs:
        if run.env is None or run.algo is None or run.seed is None or run.n_evals == 0:
            continue
        if run.status in UNUSABLE_STATUSES:
            continue
        curves.setdefault(run.key, {})[int(run.seed)] = (run.timesteps, run.returns)
    return curves


def milestone_rows(ours: Mapping[tuple[str, str], Mapping[int, tuple[np.ndarray, np.ndarray]]],
                   paper: PaperCurves | None, milestones: Sequence[float]) -> list[dict[str, object]]:
    """One row per (env, algo, milestone): ours and the paper's :class:`SeedValues`."""
    rows = []
    for env, algo in sorted(ours, key=lambda k: (natural_key(k[0]), natural_key(k[1]))):
        theirs = (paper or {}).get(paper_key(env, algo), {})
        for step in milestones:
            rows.append({"env": env, "algo": algo, "timesteps": float(step),
                         "ours": at_milestone(ours[(env, algo)], step), "paper": at_milestone(theirs, step)})
    return rows


def render_markdown(rows: Sequence[Mapping[str, object]]) -> str:
    """The milestone table as Markdown: mean ± SE [min, max] (n) for ours and the paper's."""
    lines = ["| env | algorithm | timesteps | ours | paper |", "|---|---|---|---|---|"]
    for row in rows:
        lines.append(f"| {row['env']} | {LABELS.get(str(row['algo']), row['algo'])} | "
                     f"{float(row['timesteps']) / 1e6:g}M | {row['ours'].text()} | {row['paper'].text()} |")
    return "\n".join(lines) + "\n"


def _above_every_seed(acac: SeedValues, baseline: SeedValues) -> bool:
    return bool(acac.values and baseline.values) and min(acac.values) > max(baseline.values)


def claim_lines(ours: Mapping[tuple[str, str], Mapping[int, tuple[np.ndarray, np.ndarray]]],
                paper: PaperCurves | None, milestones: Sequence[float]) -> list[str]:
    """One sentence per env that has an ACAC cell and a baseline: the claim, for the paper and for us.

    The claim at a milestone: ACAC's worst seed is above each baseline's best seed. It is stated
    at the last milestone that every one of our cells on that env reaches with at least one seed.
    An env with baselines but no ACAC cell (a control such as ovcA7, where the paper's algorithms
    all end alike) gets each algorithm's value beside the paper's instead, without a verdict.
    """
    lines = []
    for env in sorted({env for env, _ in ours}, key=natural_key):
        algos = [a for a in (CLAIM_ALGO, *BASELINES) if (env, a) in ours]
        if not algos or (CLAIM_ALGO in algos and len(algos) < 2):
            continue
        reached = [m for m in milestones if all(at_milestone(ours[(env, a)], m).n for a in algos)]
        if not reached:
            lines.append(f"{env}: no milestone is reached yet by every algorithm's runs.")
            continue
        step = reached[-1]
        if CLAIM_ALGO not in algos:
            parts = [f"{LABELS[a]} ours {at_milestone(ours[(env, a)], step).text()}, paper "
                     f"{at_milestone((paper or {}).get(paper_key(env, a), {}), step).text()}" for a in algos]
            lines.append(f"{env} at {step / 1e6:g}M (no ACAC run here): " + "; ".join(parts))
            continue
        parts = []
        for source, curves in (("paper", {a: (paper or {}).get(paper_key(env, a), {}) for a in algos}),
                               ("ours", {a: ours[(env, a)] for a in algos})):
            acac = at_milestone(curves[CLAIM_ALGO], step)
            verdicts = []
            for base in algos[1:]:
                other = at_milestone(curves[base], step)
                if not acac.n or not other.n:
                    verdicts.append(f"{LABELS[base]} n/a")
                    continue
                above = _above_every_seed(acac, other)
                verdicts.append(f"{'above' if above else 'not above'} {LABELS[base]} "
                                f"({acac.mean():.0f} vs {other.mean():.0f}, n={acac.n}/{other.n})")
            parts.append(f"{source}: " + "; ".join(verdicts))
        lines.append(f"{env} at {step / 1e6:g}M: ACAC above both baselines on every seed? " + " | ".join(parts))
    return lines


def plot_milestone_env(env: str, ours: Mapping[tuple[str, str], Mapping[int, tuple[np.ndarray, np.ndarray]]],
                       paper: PaperCurves | None, out_path: str | Path, *, max_steps: float | None = None,
                       grid_points: int = 200) -> Path | None:
    """Our seeds (thin lines) over the paper's seed band (min-max, shaded) per algorithm, for one env."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    algos = [a for a in (CLAIM_ALGO, *BASELINES) if (env, a) in ours]
    algos += sorted((a for e, a in ours if e == env and a not in algos), key=natural_key)
    if not algos:
        return None
    end = max_steps or max(float(s[-1]) for a in algos for s, _ in ours[(env, a)].values())
    grid = np.linspace(0.0, end, grid_points)
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    palette = plt.get_cmap("tab10")
    for i, algo in enumerate(algos):
        colour = palette(i % palette.N)
        theirs = (paper or {}).get(paper_key(env, algo), {})
        if theirs:
            stack = np.array([np.interp(grid, s, r, right=np.nan) for s, r in theirs.values()])
            ok = ~np.isnan(stack).any(axis=0)
            if ok.any():
                ax.fill_between(grid[ok], stack[:, ok].min(axis=0), stack[:, ok].max(axis=0), color=colour,
                                alpha=0.18, linewidth=0, label=f"paper {LABELS.get(algo, algo)} (min-max, "
                                                                f"{len(theirs)} seeds)")
        for j, (seed, (steps, returns)) in enumerate(sorted(ours[(env, algo)].items())):
            keep = steps <= end
            ax.plot(steps[keep], returns[keep], color=colour, linewidth=1.0, alpha=0.9,
                    label=f"ours {LABELS.get(algo, algo)} ({len(ours[(env, algo)])} seeds)" if j == 0 else None)
    ax.set_title(f"{env}: our seeds over the paper's seed band")
    ax.set_xlabel("timesteps")
    ax.set_ylabel("evaluation return")
    ax.set_xlim(0, end)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    out_path = Path(out_path)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_path, dpi=110)
    plt.close(fig)
    return out_path
