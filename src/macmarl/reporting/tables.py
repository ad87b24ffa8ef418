"""The final-returns table: one row per (env, algorithm), rendered as text, CSV and Markdown.

:func:`table_rows` joins the statistics with the paper's numbers and the count of runs that
were not used; the three renderers only format those rows.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Mapping, Sequence

from macmarl.reporting.paper import PaperFinal, paper_key
from macmarl.reporting.stats import CellSummary

CSV_COLUMNS = (
    "env",
    "algorithm",
    "seeds",
    "runs_not_used",
    "final_mean",
    "final_se",
    "final_iqm",
    "iqm_ci_low",
    "iqm_ci_high",
    "seeds_solved",
    "solved_threshold",
    "solved_rule",
    "seed_finals",
    "steps_reached",
    "paper_env",
    "paper_algorithm",
    "paper_mean",
    "paper_se",
    "paper_seeds",
    "paper_steps",
)

SHORTER_THAN_PAPER = 0.95  # a cell whose runs stop below this fraction of the paper's logged steps is marked


def table_rows(
    summaries: Sequence[CellSummary],
    *,
    not_used: Mapping[tuple[str, str], int] | None = None,
    paper_finals: Mapping[tuple[str, str], PaperFinal] | None = None,
    steps_reached: Mapping[tuple[str, str], float] | None = None,
) -> list[dict[str, object]]:
    """One dict per summary with every :data:`CSV_COLUMNS` field (NaN / "" where unknown);
    ``steps_reached`` is the fewest timesteps any seed of the cell reached."""
    rows = []
    for cell in summaries:
        paper_env, paper_algo = paper_key(cell.env, cell.algo)
        reference = (paper_finals or {}).get((paper_env, paper_algo))
        rows.append(
            {
                "env": cell.env,
                "algorithm": cell.algo,
                "seeds": cell.n_seeds,
                "runs_not_used": int((not_used or {}).get((cell.env, cell.algo), 0)),
                "final_mean": cell.mean,
                "final_se": cell.se,
                "final_iqm": cell.iqm,
                "iqm_ci_low": cell.iqm_ci_low,
                "iqm_ci_high": cell.iqm_ci_high,
                "seeds_solved": cell.seeds_solved,
                "solved_threshold": cell.solved_threshold,
                "solved_rule": cell.solved_rule,
                "seed_finals": ";".join(f"{s}:{v:.6g}" for s, v in zip(cell.seeds, cell.finals)),
                "steps_reached": float((steps_reached or {}).get((cell.env, cell.algo), math.nan)),
                "paper_env": paper_env if reference else "",
                "paper_algorithm": paper_algo if reference else "",
                "paper_mean": reference.mean if reference else math.nan,
                "paper_se": reference.se if reference else math.nan,
                "paper_seeds": reference.seeds if reference else "",
                "paper_steps": reference.steps if reference else math.nan,
            }
        )
    return rows


def _number(value: object, digits: int = 2) -> str:
    if isinstance(value, float):
        return "-" if math.isnan(value) else f"{value:.{digits}f}"
    return str(value)


def _steps(value: object) -> str:
    if not isinstance(value, float) or math.isnan(value):
        return "-"
    return f"{value / 1e6:.2f}M" if value >= 1e6 else f"{value / 1e3:.0f}K"


def steps_column(row: Mapping[str, object]) -> str:
    """``ours / paper`` timesteps, marked when our runs stop short of the paper's budget."""
    ours, paper = row["steps_reached"], row["paper_steps"]
    text = f"{_steps(ours)} / {_steps(paper)}"
    if isinstance(ours, float) and isinstance(paper, float) and ours < SHORTER_THAN_PAPER * paper:
        text += " (shorter)"
    return text


def _display(rows: Sequence[Mapping[str, object]], with_paper: bool) -> tuple[list[str], list[list[str]]]:
    header = ["env", "algorithm", "seeds", "not used", "final mean", "SE", "IQM", "IQM 95% CI", "solved"]
    if with_paper:
        header += ["paper mean ± SE", "steps, ours / paper"]
    body = []
    for row in rows:
        ci = "-" if row["seeds"] == 0 else f"[{_number(row['iqm_ci_low'])}, {_number(row['iqm_ci_high'])}]"
        line = [
            str(row["env"]),
            str(row["algorithm"]),
            str(row["seeds"]),
            str(row["runs_not_used"]),
            _number(row["final_mean"]),
            _number(row["final_se"]),
            _number(row["final_iqm"]),
            ci,
            f"{row['seeds_solved']}/{row['seeds']}",
        ]
        if with_paper:
            paper_mean = row["paper_mean"]
            has_paper = isinstance(paper_mean, float) and not math.isnan(paper_mean)
            line.append(f"{_number(paper_mean)} ± {_number(row['paper_se'])}" if has_paper else "-")
            line.append(steps_column(row))
        body.append(line)
    return header, body


def render_text(rows: Sequence[Mapping[str, object]], *, with_paper: bool = False) -> str:
    """A fixed-width table for the terminal (numbers right-aligned)."""
    header, body = _display(rows, with_paper)
    widths = [max(len(line[i]) for line in [header, *body]) for i in range(len(header))]

    def fmt(line: list[str]) -> str:
        cells = [c.ljust(w) if i < 2 else c.rjust(w) for i, (c, w) in enumerate(zip(line, widths))]
        return "  ".join(cells).rstrip()

    rule = "  ".join("-" * w for w in widths)
    return "\n".join([fmt(header), rule, *(fmt(line) for line in body)])


def render_markdown(rows: Sequence[Mapping[str, object]], *, with_paper: bool = False) -> str:
    """A GitHub-flavoured Markdown table."""
    header, body = _display(rows, with_paper)
    align = ["---", "---"] + ["---:"] * (len(header) - 2)
    lines = [header, align, *body]
    return "\n".join("| " + " | ".join(line) + " |" for line in lines)


def write_csv(rows: Sequence[Mapping[str, object]], path: str | Path) -> Path:
    """All :data:`CSV_COLUMNS` at full precision; NaN written as an empty cell."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, fieldnames=CSV_COLUMNS)
        writer.writeheader()
        for row in rows:
            writer.writerow(
                {k: ("" if isinstance(v, float) and math.isnan(v) else v) for k, v in row.items()}
            )
    return path
