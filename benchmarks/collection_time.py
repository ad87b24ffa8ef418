"""Milliseconds of training collection per iteration (``Runner.collect`` of ``train_freq`` episodes).

Builds the env core, learner and runner as :func:`macmarl.trainer.run_training` does, with the
env's paper settings and untrained actors, and times ``collect`` at a fixed exploration eps
(wall and process CPU time, medians over the timed iterations, after untimed warm-up ones).

    PYTHONPATH=src taskset -c 0 python benchmarks/collection_time.py --env ovcA7 --env bp10
    PYTHONPATH=src python benchmarks/collection_time.py --env ovcA11_N6 --eps 0.05 --json
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from macmarl.provenance import cpu_model


def measure(env: str, iterations: int, eps: float, warmup: int) -> dict[str, float]:
    import torch

    from macmarl.algorithms import build_learner
    from macmarl.runner import Runner
    from macmarl.train import compose_config
    from macmarl.trainer import default_core_factory

    cfg = compose_config([f"env={env}", "logger=disabled"])
    torch.set_num_threads(1)
    torch.manual_seed(0)
    core = default_core_factory(cfg)(int(cfg.train.n_env))
    core.reset(seed=0)
    learner = build_learner(cfg.algo, core.n_agents, core.obs_dim, core.n_actions, int(cfg.env.max_len),
                            float(cfg.env.gamma))
    runner = Runner(core, learner.actor, np.random.default_rng(0), float(cfg.env.gamma), "faithful")
    n = int(cfg.train.train_freq)
    for _ in range(warmup):
        runner.collect(n, eps)
    wall, cpu, steps = [], [], 0
    for _ in range(iterations):
        c0, t0 = time.process_time(), time.perf_counter()
        steps += runner.collect(n, eps).executed_steps
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    micro = steps / core.num_envs
    return {"wall_ms": 1e3 * float(np.median(wall)), "cpu_ms": 1e3 * float(np.median(cpu)),
            "cpu_us_per_micro_step": 1e6 * float(np.sum(cpu)) / micro, "env_steps": steps / iterations,
            "iterations": iterations, "eps": eps}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--env", action="append", help="env name (repeatable); default ovcA7, ovcA11_N6, bp10")
    parser.add_argument("--iterations", type=int, default=20, help="collections to time")
    parser.add_argument("--warmup", type=int, default=3, help="untimed collections first (JIT, caches)")
    parser.add_argument("--eps", type=float, default=0.3, help="exploration eps of the collections")
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    args = parser.parse_args(argv)
    envs = args.env or ["ovcA7", "ovcA11_N6", "bp10"]
    results = {env: measure(env, args.iterations, args.eps, args.warmup) for env in envs}
    if args.json:
        print(json.dumps({"cpu": cpu_model(), "results": results}, indent=2))
    else:
        print(f"CPU: {cpu_model()}")
        print(f"{'env':10s} {'wall ms':>8s} {'cpu ms':>8s} {'cpu us/step':>12s} {'env steps':>10s}")
        for env, r in results.items():
            print(f"{env:10s} {r['wall_ms']:8.1f} {r['cpu_ms']:8.1f} {r['cpu_us_per_micro_step']:12.0f} "
                  f"{r['env_steps']:10.0f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
