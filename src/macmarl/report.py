"""``macmarl-report``: aggregate a sweep's run directories into a table and learning curves.

    macmarl-report <sweep dir> [--paper-curves CSV] [--paper-final CSV] [--out DIR] [--last-frac 0.05]
    macmarl-report <sweep dir> --format marl-eval [--out DIR]

Reads every run directory below the sweep directory (see :mod:`macmarl.reporting.runs`) and
writes to ``--out`` (default ``<sweep dir>/report``):

* ``final_returns.csv`` / ``final_returns.md``: per env and algorithm the final return (mean
  of each seed's last 5% of evaluations) as mean, standard error, IQM with a bootstrap 95% CI,
  seeds solved, and the paper's mean ± SE when ``--paper-final`` is given;
* ``learning_curves.png``: one panel per env, one line per algorithm, the paper's dashed
  when ``--paper-curves`` is given;
* ``runs.csv``: every run found, with its status, final return, timesteps reached and wall time.

``--format marl-eval`` writes only ``marl_eval.json``: the sweep in the raw-data layout of
instadeepai/marl-eval (:mod:`macmarl.reporting.marl_eval`), to aggregate macmarl runs with
other results there.

Failed and unfinished runs are named (and counted) in the printed summary and the Markdown.
Smoke runs (``experiment=smoke``, checks of an install) are not results: they are skipped, and
named as skipped (``macmarl-report runs`` right after the README's first commands reports the
default run alone).
An unfinished run with evaluations (say a long run interrupted before its budget) stays out of
the table but is set beside the paper's seeds at the timesteps it reached
(:mod:`macmarl.reporting.partial`) and drawn dotted in the figure.
The functions below are importable for scripts (``benchmarks/reproduce.py``).
"""

from __future__ import annotations

import argparse
import csv
import sys
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

from macmarl.reporting.curves import DEFAULT_GRID_POINTS
from macmarl.reporting.marl_eval import write_marl_eval
from macmarl.reporting.paper import load_paper_curves, load_paper_finals
from macmarl.reporting.partial import PartialComparison, compare_unfinished
from macmarl.reporting.plots import plot_curves
from macmarl.reporting.runs import DEFAULT_STALE_AFTER_S, Run, load_runs
from macmarl.reporting.stats import aggregate, final_return, final_returns, natural_key
from macmarl.reporting.tables import render_markdown, render_text, table_rows, write_csv

__all__ = ["Report", "aggregate", "build_report", "export_marl_eval", "final_returns", "load_runs", "main",
           "plot_curves"]

WALL_S = "time/wall_s"
RUN_COLUMNS = ("name", "env", "algorithm", "seed", "status", "evaluations", "final_return", "timesteps", "wall_s",
               "detail")


@dataclass
class Report:
    """Everything one ``macmarl-report`` call computed and wrote."""

    sweep_dir: Path
    runs: list[Run]
    rows: list[dict[str, object]]
    with_paper: bool
    include_unfinished: bool
    last_frac: float
    n_boot: int = 2000
    partial: list[PartialComparison] = field(default_factory=list)
    with_paper_curves: bool = False
    files: dict[str, Path] = field(default_factory=dict)

    @property
    def unfinished(self) -> list[Run]:
        """Every run that did not finish cleanly (failed, running, stale, broken, ...)."""
        return [run for run in self.runs if not run.finished and not run.skipped]

    @property
    def skipped(self) -> list[Run]:
        """The smoke runs: checks of an install, not results."""
        return [run for run in self.runs if run.skipped]

    def summary_line(self) -> str:
        counted = [run for run in self.runs if not run.skipped]
        counts = Counter(run.status for run in counted)
        parts = ", ".join(f"{n} {status}" for status, n in sorted(counts.items()))
        found = f"{len(counted)} runs found" + (f" ({parts})" if parts else "")
        line = f"{found}; {len(self.unfinished)} did not finish"
        if self.skipped:
            line += f"; skipped {len(self.skipped)} smoke run{'s' if len(self.skipped) > 1 else ''} (not results)"
        return line

    def solved_rules(self) -> list[str]:
        rules = {str(row["env"]): str(row["solved_rule"]) for row in self.rows}
        return [f"{env}: {rule}" for env, rule in sorted(rules.items(), key=lambda kv: natural_key(kv[0]))]

    def unfinished_lines(self) -> list[str]:
        lines = []
        for run in self.unfinished:
            used = " [included: --include-unfinished]" if run.usable(self.include_unfinished) else ""
            lines.append(run.describe() + used)
        return lines

    def note_lines(self) -> list[str]:
        return [f"{run.name}: {note}" for run in self.runs for note in run.notes]

    def method_lines(self) -> list[str]:
        return [
            f"final return of a seed = mean of its last {self.last_frac:.0%} of evaluations (at least one)",
            "SE = std(ddof=1)/sqrt(seeds); IQM = mean after dropping floor(seeds/4) seeds at each end",
            f"IQM 95% CI = percentile bootstrap over seeds ({self.n_boot} resamples, seeded per cell)",
            "curves: each seed interpolated linearly onto a common timesteps grid over the range all "
            "seeds cover, then mean and SE (an assumption: the paper's plotting code is unknown)",
            *(["unfinished run = mean of its last evaluations as above, where it stands; paper = each "
               "paper seed's curve interpolated at those evaluations' timesteps, averaged; dotted in the "
               "figure"] if self.partial else []),
        ]

    def sections(self) -> list[tuple[str, list[str]]]:
        """(title, lines) of every section below the table, shared by the text and Markdown forms."""
        sections = [("Seeds solved", self.solved_rules())]
        if self.unfinished:
            title = f"Runs that did not finish ({len(self.unfinished)} of {len(self.runs)}; not in the table unless marked)"
            sections.append((title, self.unfinished_lines()))
        if self.skipped:
            sections.append((f"Skipped: smoke runs ({len(self.skipped)})", [run.describe() for run in self.skipped]))
        if self.partial:
            sections.append(("Unfinished runs beside the paper at the same timesteps",
                             [p.describe(self.with_paper_curves) for p in self.partial]))
        if self.note_lines():
            sections.append(("Notes", self.note_lines()))
        sections.append(("Method", self.method_lines()))
        return sections

    def text(self) -> str:
        """The printed form: summary line, fixed-width table, sections."""
        table = render_text(self.rows, with_paper=self.with_paper) if self.rows else "(no identified runs)"
        parts = [f"Sweep {self.sweep_dir}: {self.summary_line()}", table]
        parts += [f"{title}:\n" + "\n".join(f"  {line}" for line in lines) for title, lines in self.sections()]
        return "\n\n".join(parts)

    def markdown(self) -> str:
        """The ``final_returns.md`` form, with the figure linked at the end."""
        table = render_markdown(self.rows, with_paper=self.with_paper) if self.rows else "(no identified runs)"
        parts = [f"# Sweep report: `{self.sweep_dir}`", self.summary_line() + ".", "## Final returns", table]
        parts += [f"## {title}\n\n" + "\n".join(f"- {line}" for line in lines) for title, lines in self.sections()]
        if "curves" in self.files:
            parts.append(f"![learning curves]({self.files['curves'].name})")
        return "\n\n".join(parts) + "\n"


def _write_runs_csv(runs: Sequence[Run], path: Path, last_frac: float) -> Path:
    with path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(RUN_COLUMNS)
        for run in runs:
            final = final_return(run.returns, last_frac) if run.n_evals else ""
            reached = int(run.timesteps[-1]) if run.n_evals else ""
            wall = run.metrics.get(WALL_S, ())
            wall_s = round(float(wall[-1]), 1) if len(wall) else ""  # at the last evaluation
            writer.writerow([run.name, run.env or "", run.algo or "", "" if run.seed is None else run.seed,
                             run.status, run.n_evals, final, reached, wall_s, run.detail])
    return path


def build_report(
    sweep_dir: str | Path,
    *,
    out_dir: str | Path | None = None,
    paper_curves: str | Path | None = None,
    paper_final: str | Path | None = None,
    last_frac: float = 0.05,
    include_unfinished: bool = False,
    stale_after_s: float = DEFAULT_STALE_AFTER_S,
    n_boot: int = 2000,
    bootstrap_seed: int = 0,
    grid_points: int = DEFAULT_GRID_POINTS,
    include_smoke: bool = False,
) -> Report:
    """Load, aggregate and write the report of ``sweep_dir``; bad input raises ValueError."""
    sweep_dir = Path(sweep_dir)
    # Read the reference files first: a typo in their path should fail before any work.
    finals_reference = load_paper_finals(paper_final) if paper_final else None
    curves_reference = load_paper_curves(paper_curves) if paper_curves else None
    runs = load_runs(sweep_dir, stale_after_s=stale_after_s, include_smoke=include_smoke)
    finals = final_returns(runs, last_frac, include_unfinished=include_unfinished)
    summaries = aggregate(finals, n_boot=n_boot, seed=bootstrap_seed)
    not_used = Counter(run.key for run in runs if run.stands_for_seed and not run.usable(include_unfinished))
    reached: dict[tuple[str, str], float] = {}
    for run in runs:
        if run.stands_for_seed and run.usable(include_unfinished):
            last = float(run.timesteps[-1])
            reached[run.key] = min(reached.get(run.key, last), last)
    rows = table_rows(summaries, not_used=not_used, paper_finals=finals_reference, steps_reached=reached)
    partial = [] if include_unfinished else compare_unfinished(runs, curves_reference, last_frac)
    report = Report(sweep_dir, runs, rows, finals_reference is not None, include_unfinished, last_frac, n_boot,
                    partial, curves_reference is not None)

    out = Path(out_dir) if out_dir is not None else sweep_dir / "report"
    out.mkdir(parents=True, exist_ok=True)
    report.files["table_csv"] = write_csv(rows, out / "final_returns.csv")
    report.files["runs_csv"] = _write_runs_csv(runs, out / "runs.csv", last_frac)
    figure = plot_curves(
        runs, out / "learning_curves.png", paper_curves=curves_reference,
        include_unfinished=include_unfinished, grid_points=grid_points,
    )
    if figure is not None:
        report.files["curves"] = figure
    markdown_path = out / "final_returns.md"
    markdown_path.write_text(report.markdown(), encoding="utf-8")
    report.files["table_md"] = markdown_path
    return report


def export_marl_eval(
    sweep_dir: str | Path,
    *,
    out_dir: str | Path | None = None,
    last_frac: float = 0.05,
    include_unfinished: bool = False,
    stale_after_s: float = DEFAULT_STALE_AFTER_S,
) -> tuple[Path, list[Run]]:
    """Write ``<out>/marl_eval.json`` (default out: ``<sweep dir>/report``); returns it and the runs found."""
    sweep_dir = Path(sweep_dir)
    runs = load_runs(sweep_dir, stale_after_s=stale_after_s)
    out = Path(out_dir) if out_dir is not None else sweep_dir / "report"
    out.mkdir(parents=True, exist_ok=True)
    path = write_marl_eval(runs, out / "marl_eval.json", last_frac=last_frac, include_unfinished=include_unfinished)
    return path, runs


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="macmarl-report",
        description="Aggregate a macmarl sweep: final-returns table (CSV + Markdown) and learning-curve PNG.",
    )
    add = parser.add_argument
    add("sweep_dir", type=Path, help="directory holding the sweep's run directories")
    add("--paper-curves", type=Path, help="the paper's curves CSV (env,algorithm,seed,timesteps,eval_return)")
    add("--paper-final", type=Path, help="the paper's final-returns CSV (paper_final_returns.csv format)")
    add("--out", type=Path, help="output directory (default: <sweep dir>/report)")
    add("--last-frac", type=float, default=0.05,
        help="fraction of the last evaluations averaged into a seed's final return (default 0.05)")
    add("--include-unfinished", action="store_true",
        help="also use runs that have not finished (e.g. to look at a sweep in progress)")
    add("--include-smoke", action="store_true",
        help="also use experiment=smoke runs, which are skipped otherwise (to check the report on a smoke sweep)")
    add("--stale-hours", type=float, default=DEFAULT_STALE_AFTER_S / 3600,
        help="a 'running' run unchanged for this long is reported as stale (default 1)")
    add("--bootstrap", type=int, default=2000, help="bootstrap resamples for the IQM CI (default 2000)")
    add("--bootstrap-seed", type=int, default=0, help="seed of the bootstrap (default 0)")
    add("--format", choices=("report", "marl-eval"), default="report",
        help="report: table, curves, runs list (default); marl-eval: only marl_eval.json for instadeepai/marl-eval")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``macmarl-report``; returns 0, or 2 on bad input (message on stderr)."""
    args = _parser().parse_args(argv)
    if args.format == "marl-eval":
        try:
            path, runs = export_marl_eval(args.sweep_dir, out_dir=args.out, last_frac=args.last_frac,
                                          include_unfinished=args.include_unfinished,
                                          stale_after_s=args.stale_hours * 3600)
        except (ValueError, FileNotFoundError) as exc:
            print(f"macmarl-report: error: {exc}", file=sys.stderr)
            return 2
        used = sum(run.stands_for_seed and run.usable(args.include_unfinished) for run in runs)
        smoke = sum(run.skipped for run in runs)
        skipped = f"; skipped {smoke} smoke run{'s' if smoke > 1 else ''} (not results)" if smoke else ""
        print(f"Wrote {path}: {used} of {len(runs) - smoke} runs (marl-eval raw-data layout){skipped}")
        return 0
    try:
        report = build_report(
            args.sweep_dir,
            out_dir=args.out,
            paper_curves=args.paper_curves,
            paper_final=args.paper_final,
            last_frac=args.last_frac,
            include_unfinished=args.include_unfinished,
            stale_after_s=args.stale_hours * 3600,
            n_boot=args.bootstrap,
            bootstrap_seed=args.bootstrap_seed,
            include_smoke=args.include_smoke,
        )
    except (ValueError, FileNotFoundError) as exc:
        print(f"macmarl-report: error: {exc}", file=sys.stderr)
        return 2
    print(report.text())
    if "curves" not in report.files:
        print("\nNo learning curves: no usable run has evaluations.")
    print("\nWrote " + ", ".join(str(path) for path in report.files.values()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
