"""Escape rates on BoxPushing over seeds (issue 26): how many seeds find the big box.

    python benchmarks/diagnostics/escape_rates.py benchmarks/results/escape_rates/runs [more sweep dirs] [--json F]

A seed *escapes* when its final return (the report's: mean of the last 5 % of evaluations) is
above 200: every BoxPushing run ends either near the big-box optimum (~299) or at the two small
boxes (~39), so the threshold only separates the two. Per (sweep, env, algo) cell it prints the
escapes, the Wilson 95 % interval, and one-sided Fisher exact p-values for "this rate is lower
than the reference's": the paper's own logs (bp6 5/5, bp8 4/5, bp10 4/5), the released code run
on our machines (bp10: ``--released``, one CSV per seed, same rule), and both pooled. With
``--baseline ALGO`` a cell of another algorithm is also tested for being *higher* than that
algorithm's cell of the same env (the variant against the default).
Only finished runs count; unfinished ones are listed.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
from pathlib import Path

from scipy.stats import fisher_exact

from macmarl.reporting.runs import load_runs
from macmarl.reporting.stats import final_return

ESCAPE_THRESHOLD = 200.0  # between the small-box optimum (~39) and the big box (~299)
PAPER = {"bp6": (5, 5), "bp8": (4, 5), "bp10": (4, 5)}  # (escaped, seeds) in the paper's logs
RELEASED = Path("/work/shared/reference/released_bp10")


def wilson(k: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion k/n (95 % by default)."""
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return (max(0.0, centre - half), min(1.0, centre + half))


def p_compare(k: int, n: int, ref: tuple[int, int], alternative: str = "less") -> float:
    """One-sided Fisher exact p for "k/n is lower (``less``) / higher (``greater``) than ref[0]/ref[1]"."""
    return float(fisher_exact([[k, n - k], [ref[0], ref[1] - ref[0]]], alternative=alternative)[1])


def released_outcomes(folder: Path) -> dict[int, bool]:
    """{seed: escaped} of the released code's bp10 curves (``seed<k>.csv``: timesteps, eval_return)."""
    out = {}
    for path in sorted(folder.glob("seed*.csv")):
        with open(path) as f:
            returns = [float(row["eval_return"]) for row in csv.DictReader(f)]
        out[int(path.stem[4:])] = final_return(returns) > ESCAPE_THRESHOLD
    return out


def cells(sweep_dirs: list[Path]) -> tuple[dict[tuple[str, str, str], dict[int, float]], list[str]]:
    """{(sweep, env, algo): {seed: final return}} of the finished runs, and the unfinished runs' names."""
    found: dict[tuple[str, str, str], dict[int, float]] = {}
    unfinished = []
    for sweep in sweep_dirs:
        label = sweep.parent.name if sweep.name == "runs" else sweep.name
        for run in load_runs(sweep):
            if not run.stands_for_seed:
                continue
            if run.usable():
                found.setdefault((label, *run.key), {})[int(run.seed)] = final_return(run.returns)
            else:
                unfinished.append(f"{label}/{run.name} ({run.status})")
    return found, unfinished


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("sweeps", nargs="+", type=Path, help="sweep directories (a results/<name>/runs folder)")
    p.add_argument("--released", type=Path, default=RELEASED, help="the released code's bp10 curves")
    p.add_argument("--baseline", default="acac", help="algorithm the others are tested against (higher)")
    p.add_argument("--json", type=Path, default=None, help="also write the table here")
    args = p.parse_args(argv)
    found, unfinished = cells(args.sweeps)
    released = released_outcomes(args.released) if args.released.is_dir() else {}
    ref_bp10 = (sum(released.values()), len(released))
    rows = []
    for (label, env, algo), finals in sorted(found.items()):
        n, k = len(finals), sum(v > ESCAPE_THRESHOLD for v in finals.values())
        lo, hi = wilson(k, n)
        row = {"sweep": label, "env": env, "algo": algo, "escaped": k, "seeds": n, "wilson_lo": lo, "wilson_hi": hi,
               "failed_seeds": sorted(s for s, v in finals.items() if v <= ESCAPE_THRESHOLD)}
        if env in PAPER:
            row["p_lower_than_paper"] = p_compare(k, n, PAPER[env])
        if env == "bp10" and released:
            row["p_lower_than_released"] = p_compare(k, n, ref_bp10)
            row["p_lower_than_paper_and_released"] = p_compare(k, n, (ref_bp10[0] + 4, ref_bp10[1] + 5))
        base = next((v for (lb, e, a), v in found.items() if e == env and a == args.baseline), None)
        if algo != args.baseline and base:
            bk = sum(v > ESCAPE_THRESHOLD for v in base.values())
            row[f"p_higher_than_{args.baseline}"] = p_compare(k, n, (bk, len(base)), "greater")
        rows.append(row)
    if released:
        lo, hi = wilson(*ref_bp10)
        print(f"released code bp10: {ref_bp10[0]}/{ref_bp10[1]} escaped (Wilson 95 % {lo:.2f}-{hi:.2f}); "
              f"failed seeds {sorted(s for s, e in released.items() if not e)}")
    for row in rows:
        tests = "  ".join(f"{k[2:]}={v:.3g}" for k, v in row.items() if k.startswith("p_"))
        print(f"{row['sweep']:24s} {row['env']:5s} {row['algo']:22s} {row['escaped']:2d}/{row['seeds']:<2d} "
              f"Wilson 95 % {row['wilson_lo']:.2f}-{row['wilson_hi']:.2f}  {tests}  failed {row['failed_seeds']}")
    for name in unfinished:
        print(f"not counted (unfinished): {name}")
    if args.json:
        args.json.write_text(json.dumps({"threshold": ESCAPE_THRESHOLD, "paper": PAPER,
                                         "released_bp10": list(ref_bp10), "cells": rows,
                                         "unfinished": unfinished}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
