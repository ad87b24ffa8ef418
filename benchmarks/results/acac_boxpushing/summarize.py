"""Summarise the item-9 runs: per-seed final return (mean of each seed's last 5% of evaluations,
the paper's definition), steps to reach 90% of the optimum, and a curve plot next to the paper's.

    python benchmarks/results/acac_boxpushing/summarize.py [--paper /path/to/paper_final_returns.csv]
"""

from __future__ import annotations

import argparse
import csv
import json
import math
from pathlib import Path

HERE = Path(__file__).resolve().parent
OPTIMUM = {"bp6": 299.4, "bp8": 299.2, "bp10": 298.9}  # spec boxpushing.md section 9


def load(path: Path) -> tuple[list[int], list[float]]:
    with open(path) as f:
        rows = list(csv.DictReader(f))
    return [int(r["timesteps"]) for r in rows], [float(r["eval/return_mean"]) for r in rows]


def final_return(returns: list[float]) -> float:
    n = max(1, math.ceil(0.05 * len(returns)))
    return sum(returns[-n:]) / n


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--paper", default="/work/shared/reference/paper_final_returns.csv")
    args = parser.parse_args()
    summary: dict[str, dict] = {}
    for path in sorted((HERE / "curves").glob("*_seed*.csv")):
        env, seed = path.stem.rsplit("_seed", 1)
        steps, rets = load(path)
        if not rets:
            continue
        target = 0.9 * OPTIMUM.get(env, max(rets))
        reach = next((s for s, r in zip(steps, rets) if r >= target), None)
        summary.setdefault(env, {})[f"seed{seed}"] = {
            "final_return": round(final_return(rets), 3), "timesteps": steps[-1], "evaluations": len(rets),
            "steps_to_90pct_optimum": reach}
    for env, seeds in summary.items():
        finals = [s["final_return"] for s in seeds.values()]
        mean = sum(finals) / len(finals)
        se = (sum((x - mean) ** 2 for x in finals) / max(len(finals) - 1, 1)) ** 0.5 / len(finals) ** 0.5
        seeds["mean"] = round(mean, 3)
        seeds["stderr"] = round(se, 3)
        seeds["n_seeds"] = len(finals)
    paper = {}
    if Path(args.paper).exists():
        with open(args.paper) as f:
            for row in csv.DictReader(f):
                if row["algorithm"] == "acac" and row["env"] in summary:
                    paper[row["env"]] = row
    (HERE / "final_returns.json").write_text(json.dumps({"ours": summary, "paper": paper}, indent=2))
    for env, seeds in summary.items():
        per = ", ".join(f"{k}: {v['final_return']}" for k, v in seeds.items() if k.startswith("seed"))
        print(f"{env}: mean {seeds['mean']} +- {seeds['stderr']} ({seeds['n_seeds']} seeds) [{per}]")
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return
    envs = sorted(summary)
    fig, axes = plt.subplots(1, len(envs), figsize=(5 * len(envs), 3.5), squeeze=False)
    for ax, env in zip(axes[0], envs):
        for path in sorted((HERE / "curves").glob(f"{env}_seed*.csv")):
            steps, rets = load(path)
            ax.plot(steps, rets, lw=1, label=path.stem.split("_")[-1])
        ax.set_title(f"ACAC {env}")
        ax.set_xlabel("timesteps (completed training episodes)")
        ax.set_ylabel("eval return")
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(HERE / "curves.png", dpi=100)


if __name__ == "__main__":
    main()
