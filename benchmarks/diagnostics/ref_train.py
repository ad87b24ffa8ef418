#!/usr/bin/env python
"""Train the released ACAC code (LGAI-Research/acac) on BoxPushing and write its learning curve as CSV.

The reference is imported from ``--ref`` and run through its own training loop
(``AgentCentricActorCritic.learn``) with its launcher's parameters for ``--env`` (default.json
<- alg/acac.json <- env/<env>.json), on the CPU, seeded as its launcher seeds (seed 0 is left
unseeded there: use seeds >= 1). Only two things are changed, neither touching learning: its
checkpoint and best-policy files are not written, and the budget is ``--timesteps`` (its
``total_epi`` is set to ``timesteps / env_terminate_step``).

One CSV per seed, one row per evaluation (every 96 counted episodes on BoxPushing), written
as the run goes (``<out>.partial``, renamed when the run finishes; a finished CSV is skipped):
``timesteps`` (the reference's Timesteps: lengths of all completed training episodes, updated
at evaluation), ``episodes`` (its counted episodes, epi_count), ``eval/return_mean`` (mean over
every completed evaluation episode, its logged Eval/Return), ``eval/return_last`` (mean of the
last ``eval_num_epi`` of them, what it keeps for the best-policy choice), ``eval/episodes``,
``train/return_mean``, ``charts/epsilon``, ``time/wall_s``. Column names follow macmarl's
``metrics.csv``.

    taskset -c 0 /tmp/refvenv/bin/python benchmarks/diagnostics/ref_train.py --ref /tmp/acac_ref \\
        --env bp10 --seeds 10,11,12 --timesteps 200000 --out-dir benchmarks/diagnostics/data/reference_bp10
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import refload  # noqa: E402

COLUMNS = ["timesteps", "episodes", "eval/return_mean", "eval/return_last", "eval/episodes", "train/return_mean",
           "charts/epsilon", "time/wall_s"]


def parse() -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--ref", required=True, help="checkout of LGAI-Research/acac")
    ap.add_argument("--env", default="bp10", choices=["bp6", "bp8", "bp10"])
    ap.add_argument("--seeds", required=True, help="comma-separated seeds (>= 1), run one after another")
    ap.add_argument("--timesteps", type=int, default=200_000)
    ap.add_argument("--out-dir", type=Path, required=True, help="one seed<k>.csv per seed")
    ap.add_argument("--threads", type=int, default=1, help="torch threads")
    return ap.parse_args()


def run_seed(ref: Path, env: str, seed: int, timesteps: int, out: Path) -> None:
    import numpy as np

    import acac.acac_marl.algs.acac as ref_alg

    if out.exists():
        print(f"{out} exists; skipped", file=sys.stderr)
        return
    if seed < 1:
        raise SystemExit("seed 0 is not seeded by the reference launcher (quirk 14); use seeds >= 1")
    probe = refload.reference_args(ref, env, seed)
    total_epi = timesteps // int(probe.env_terminate_step)
    partial = out.with_name(out.name + ".partial")
    partial.parent.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    with open(os.devnull, "w") as quiet, contextlib.redirect_stdout(quiet):
        algo, args = refload.build_reference(ref, env, seed, total_epi=total_epi)
    ref_alg.save_policies = lambda *a, **k: None  # best-policy files: not needed here
    algo.save_fn = lambda *a, **k: None  # checkpoints: not needed here
    runner = algo.envs_runner
    captured = {}
    get_diag, log_diag = runner.get_diagnostics, algo.log_diagnostics

    def get_diagnostics():
        captured["d"] = get_diag()
        return captured["d"]

    with open(partial, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=COLUMNS)
        writer.writeheader()

        def log_diagnostics(epi_count, eps):
            log_diag(epi_count, eps)
            d = captured["d"]
            row = {"timesteps": int(algo.total_timesteps), "episodes": int(epi_count),
                   "eval/return_mean": float(np.mean(d["Eval/Return"])), "eval/return_last": float(algo.eval_returns[-1]),
                   "eval/episodes": int(len(d["Eval/Return"])), "train/return_mean": float(np.mean(d["Train/Return"])),
                   "charts/epsilon": float(eps), "time/wall_s": round(time.perf_counter() - t0, 2)}
            writer.writerow(row)
            fh.flush()
            print(f"seed {seed}: {row['timesteps']} steps, eval {row['eval/return_mean']:.2f} "
                  f"({row['time/wall_s']:.0f} s)", file=sys.stderr, flush=True)

        runner.get_diagnostics, algo.log_diagnostics = get_diagnostics, log_diagnostics
        with open(os.devnull, "w") as quiet, contextlib.redirect_stdout(quiet):
            algo.learn()  # closes its env workers at the end
    partial.replace(out)
    print(f"wrote {out} ({time.perf_counter() - t0:.0f} s)", file=sys.stderr)


def main() -> None:
    args = parse()
    ref = refload.add_paths(args.ref)
    import torch

    torch.set_num_threads(args.threads)
    for s in [int(x) for x in args.seeds.split(",") if x.strip()]:
        run_seed(ref, args.env, s, args.timesteps, args.out_dir / f"seed{s}.csv")


if __name__ == "__main__":
    main()
