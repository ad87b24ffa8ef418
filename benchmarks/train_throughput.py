"""Throughput of full ACAC training (collection + updates + evaluations) in micro env steps per second.

Runs the real training loop (``macmarl.trainer.run_training``) with the env's paper settings
for a fixed number of iterations in a temporary run directory, once per learner precision
(``fp32``, and ``bf16`` where the CPU has bf16 units), and prints a table, or with ``--json``
JSON keyed by env, then measure, then precision (with the CPU model and its bf16 support). ``micro_steps_per_s`` counts every executed env
micro-step of training collection; ``counted_steps_per_s`` only those of completed training
episodes (the paper's Timesteps; lower under the faithful protocol, which discards in-flight
episodes at every collection). ``collect_ms`` / ``update_ms`` / ``eval_ms`` are the mean
wall time per iteration of ``Runner.collect``, ``learner.update`` and evaluation, timed
inside that same loop; ``aten_calls_per_update`` counts the ATen operator events (views
included) that the torch profiler records for one update (the last warm-up one).

    PYTHONPATH=src taskset -c 0 python benchmarks/train_throughput.py
    PYTHONPATH=src python benchmarks/train_throughput.py --env ovcA7 --iterations 30 --json
    PYTHONPATH=src python benchmarks/train_throughput.py --env bp10 --precision fp32   # one precision only
"""

from __future__ import annotations

import argparse
import contextlib
import json
import platform
import sys
import tempfile
import time
from pathlib import Path

DEFAULT_ENVS = ("bp10", "ovcA7")


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


@contextlib.contextmanager
def timed_loop(count_update: int | None):
    """Time ``Runner.collect``, ``Runner.evaluate`` and every learner's ``update`` while active;
    profile update number ``count_update`` (1-based) for its ATen event count."""
    from torch.profiler import ProfilerActivity, profile

    from macmarl.algorithms.learner import ActorCriticLearner
    from macmarl.algorithms.td_learner import MacroTDLearner
    from macmarl.runner import Runner

    totals = {"collect": 0.0, "evaluate": 0.0, "update": 0.0, "updates": 0, "aten_calls": None}
    originals = [(Runner, "collect"), (Runner, "evaluate"), (ActorCriticLearner, "update"), (MacroTDLearner, "update")]
    saved = [(cls, name, cls.__dict__[name]) for cls, name in originals if name in cls.__dict__]

    def wrap(fn, key):
        def timed(self, *args, **kwargs):
            if key == "update":
                totals["updates"] += 1
                if totals["updates"] == count_update:
                    with profile(activities=[ProfilerActivity.CPU]) as prof:
                        out = fn(self, *args, **kwargs)
                    totals["aten_calls"] = sum(1 for e in prof.events() if e.name.startswith("aten::"))
                    return out
            t0 = time.perf_counter()
            out = fn(self, *args, **kwargs)
            totals[key] += time.perf_counter() - t0
            return out
        return timed

    for cls, name, fn in saved:
        setattr(cls, name, wrap(fn, "update" if name == "update" else name))
    try:
        yield totals
    finally:
        for cls, name, fn in saved:
            setattr(cls, name, fn)


def measure(env: str, precision: str, iterations: int, collection: str, warmup: int,
            threads: int = 1) -> dict[str, float]:
    from macmarl.train import compose_config
    from macmarl.trainer import run_training

    overrides = [f"env={env}", "logger=disabled", "logger.progress=none", f"train.collection={collection}",
                 "total_timesteps=1000000000000", "train.checkpoint_every=0", f"train.torch_threads={threads}"]
    if precision != "fp32":  # the default; left out, the script also times trees that predate the setting
        overrides.append(f"train.precision={precision}")
    warm = compose_config(overrides + [f"train.max_iterations={warmup}"])
    cfg = compose_config(overrides + [f"train.max_iterations={iterations}"])
    with tempfile.TemporaryDirectory() as tmp:
        with timed_loop(count_update=warmup) as counted:
            run_training(warm, Path(tmp) / "warmup")  # JIT compilation and imports outside the timing
        with timed_loop(count_update=None) as t:
            t0 = time.perf_counter()
            res = run_training(cfg, Path(tmp) / "run")
            wall = time.perf_counter() - t0
    its = max(res.iterations, 1)
    return {"micro_steps_per_s": res.env_steps / wall, "counted_steps_per_s": res.timesteps / wall,
            "wall_s": wall, "iterations": res.iterations, "env_steps": res.env_steps,
            "counted_steps": res.timesteps, "torch_threads": threads,
            "collect_ms": 1e3 * t["collect"] / its, "update_ms": 1e3 * t["update"] / its,
            "eval_ms": 1e3 * t["evaluate"] / its, "aten_calls_per_update": counted["aten_calls"]}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--env", action="append", help="env name (repeatable); default bp10 and ovcA7")
    parser.add_argument("--iterations", type=int, default=150, help="training iterations to time")
    parser.add_argument("--warmup", type=int, default=6, help="untimed iterations run first (>= 1)")
    parser.add_argument("--collection", default="faithful", choices=("faithful", "continuous"))
    parser.add_argument("--threads", type=int, default=1, help="torch threads of the run (train.torch_threads)")
    parser.add_argument("--precision", action="append", choices=("fp32", "bf16"),
                        help="learner precision (repeatable); default fp32 and, where supported, bf16")
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    args = parser.parse_args(argv)
    if args.warmup < 1:
        parser.error("--warmup must be >= 1 (the ATen count is taken on the last warm-up update)")
    import macmarl_envs
    import torch

    from macmarl.algorithms.precision import bf16_support

    envs = args.env or [e for e in DEFAULT_ENVS if e in macmarl_envs.list_envs()]
    unknown = [e for e in envs if e not in macmarl_envs.list_envs()]
    if unknown:
        parser.error(f"unknown env(s) {unknown}; known: {macmarl_envs.list_envs()}")
    bf16_ok, bf16_why = bf16_support(torch.device("cpu"))
    precisions = args.precision or (["fp32", "bf16"] if bf16_ok else ["fp32"])
    if "bf16" in precisions and not bf16_ok:
        parser.error(f"--precision bf16: {bf16_why}")
    machine = {"cpu": cpu_model(), "bf16_support": bf16_why if bf16_ok else f"none ({bf16_why})"}
    runs = {env: {p: measure(env, p, args.iterations, args.collection, args.warmup, args.threads)
                  for p in precisions} for env in envs}
    if args.json:  # env -> measure -> precision (the machine's lines as plain values)
        print(json.dumps({env: {**machine, **{k: {p: r[p][k] for p in precisions} for k in r[precisions[0]]}}
                          for env, r in runs.items()}, indent=2))
        return 0
    print(f"CPU: {machine['cpu']}; bf16: {machine['bf16_support']}; {args.threads} torch thread(s)")
    print(f"{'env':10s} {'precision':9s} {'micro steps/s':>14s} {'counted/s':>10s} {'collect ms':>11s} "
          f"{'update ms':>10s} {'eval ms':>8s} {'ATen/update':>12s} {'wall s':>7s} {'iters':>6s}")
    for env, r in runs.items():
        for p in precisions:
            m = r[p]
            print(f"{env:10s} {p:9s} {m['micro_steps_per_s']:14.0f} {m['counted_steps_per_s']:10.0f} "
                  f"{m['collect_ms']:11.1f} {m['update_ms']:10.1f} {m['eval_ms']:8.1f} "
                  f"{m['aten_calls_per_update']:12d} {m['wall_s']:7.1f} {m['iterations']:6d}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
