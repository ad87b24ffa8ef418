"""Throughput of full ACAC training (collection + updates + evaluations) in micro env steps per second.

Runs the real training loop (``macmarl.trainer.run_training``) with the env's paper settings
for a fixed number of iterations in a temporary run directory and prints a table, or JSON
keyed by env then measure with ``--json``. ``micro_steps_per_s`` counts every executed env
micro-step of training collection; ``counted_steps_per_s`` only those of completed training
episodes (the paper's Timesteps; lower under the faithful protocol, which discards in-flight
episodes at every collection).

    PYTHONPATH=src taskset -c 0 python benchmarks/train_throughput.py
    PYTHONPATH=src python benchmarks/train_throughput.py --env bp10 --iterations 200 --json
    PYTHONPATH=src python benchmarks/train_throughput.py --env ovcA7 --threads 2   # both cores for one run
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

DEFAULT_ENVS = ("bp10", "ovcA7")


def measure(env: str, iterations: int, collection: str, warmup: int, threads: int = 1) -> dict[str, float]:
    from hydra import compose, initialize_config_dir

    from macmarl.config import register_configs
    from macmarl.train import CONF_DIR
    from macmarl.trainer import run_training

    register_configs()
    overrides = [f"env={env}", "logger=disabled", "logger.progress=none", f"train.collection={collection}",
                 "total_timesteps=1000000000000", "train.checkpoint_every=0", f"train.torch_threads={threads}"]
    with initialize_config_dir(str(CONF_DIR), version_base="1.3"):
        warm = compose("config", overrides=overrides + [f"train.max_iterations={warmup}"])
        cfg = compose("config", overrides=overrides + [f"train.max_iterations={iterations}"])
    with tempfile.TemporaryDirectory() as tmp:
        run_training(warm, Path(tmp) / "warmup")  # JIT compilation and imports outside the timing
        t0 = time.perf_counter()
        res = run_training(cfg, Path(tmp) / "run")
        wall = time.perf_counter() - t0
    return {"micro_steps_per_s": res.env_steps / wall, "counted_steps_per_s": res.timesteps / wall,
            "wall_s": wall, "iterations": res.iterations, "env_steps": res.env_steps,
            "counted_steps": res.timesteps, "torch_threads": threads}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--env", action="append", help="env name (repeatable); default bp10 and ovcA7")
    parser.add_argument("--iterations", type=int, default=150, help="training iterations to time")
    parser.add_argument("--warmup", type=int, default=6, help="untimed iterations run first")
    parser.add_argument("--collection", default="faithful", choices=("faithful", "continuous"))
    parser.add_argument("--threads", type=int, default=1, help="torch threads of the run (train.torch_threads)")
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    args = parser.parse_args(argv)
    import macmarl_envs

    envs = args.env or [e for e in DEFAULT_ENVS if e in macmarl_envs.list_envs()]
    unknown = [e for e in envs if e not in macmarl_envs.list_envs()]
    if unknown:
        parser.error(f"unknown env(s) {unknown}; known: {macmarl_envs.list_envs()}")
    results = {env: measure(env, args.iterations, args.collection, args.warmup, args.threads) for env in envs}
    if args.json:
        print(json.dumps(results, indent=2))
    else:
        print(f"{'env':10s} {'micro steps/s':>14s} {'counted/s':>10s} {'wall s':>8s} {'iters':>6s}")
        for env, r in results.items():
            print(f"{env:10s} {r['micro_steps_per_s']:14.0f} {r['counted_steps_per_s']:10.0f} {r['wall_s']:8.1f} "
                  f"{r['iterations']:6d}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
