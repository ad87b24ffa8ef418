"""Write a sweep's milestone report: our seeds beside the paper's at fixed timesteps, one figure
per env, and one sentence per env on the paper's claim (ACAC above both padding baselines).

    python benchmarks/milestone_report.py benchmarks/results/overcooked_claim/runs \
        --out benchmarks/results/overcooked_claim/report --milestones 2e6,5e6,10e6

Writes ``milestones.md`` (table and claim sentences) and ``milestones_<env>.png`` into ``--out``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from macmarl.reporting.milestones import (
    claim_lines,
    milestone_rows,
    our_curves,
    plot_milestone_env,
    render_markdown,
)
from macmarl.reporting.paper import load_paper_curves
from macmarl.reporting.runs import load_runs

HERE = Path(__file__).resolve().parent


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", type=Path, help="directory holding the run directories")
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--milestones", default="2e6,5e6,10e6", help="comma-separated timesteps")
    p.add_argument("--paper-curves", type=Path, default=HERE / "reference" / "paper_curves.csv")
    args = p.parse_args(argv)
    try:
        milestones = [float(m) for m in args.milestones.split(",")]
    except ValueError:
        p.error(f"--milestones must be comma-separated numbers, got {args.milestones!r}")
    runs = load_runs(args.runs)
    ours = our_curves(runs)
    paper = load_paper_curves(args.paper_curves)
    rows = milestone_rows(ours, paper, milestones)
    args.out.mkdir(parents=True, exist_ok=True)
    status = sorted(f"{r.name}: {r.status}, {int(r.timesteps[-1]) if r.n_evals else 0} timesteps" for r in runs)
    text = ["# Milestones: our seeds beside the paper's", "",
            ("Each seed's curve (ours and the paper's) is linearly interpolated at the milestone; "
             "mean ± SE [min, max] over the seeds that reach it (n). Unfinished runs count up to where they stand."),
            "", render_markdown(rows), "## The claim", ""]
    text += [f"- {line}" for line in claim_lines(ours, paper, milestones)]
    text += ["", "## Runs", ""] + [f"- {line}" for line in status]
    (args.out / "milestones.md").write_text("\n".join(text) + "\n")
    for env in sorted({env for env, _ in ours}):
        plot_milestone_env(env, ours, paper, args.out / f"milestones_{env}.png", max_steps=max(milestones))
    print(f"wrote {args.out / 'milestones.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
