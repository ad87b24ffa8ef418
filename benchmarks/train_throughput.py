"""Throughput of full training (collection + updates + evaluations) in micro env steps per second.

Runs the real training loop (``macmarl.trainer.run_training``) with the env's paper settings and
the algorithm's config (``--algo``, default ``acac``) in a temporary run directory, once per
learner precision (``fp32``, and ``bf16`` where the CPU has bf16 units), and prints a table, or
with ``--json`` JSON keyed by env, then measure, then precision (with the CPU model, its bf16
support and the recommended precision).

What is counted, as the trainer counts it: the timed run covers a whole number of evaluation
periods (``--iterations`` is rounded up to a multiple of ``eval_freq / train_freq`` iterations),
so every env includes its evaluations in proportion (``evaluations`` says how many ran).
``micro_steps_per_s`` counts every executed env micro-step of training collection (evaluation
steps are not added); ``counted_steps_per_s`` only those of completed training episodes (the
trainer's ``counted_steps``, the paper's Timesteps; lower under the faithful protocol, which
discards in-flight episodes at every collection). Rates are per **wall-clock** second of the
timed run; ``cpu_s`` is the process CPU time over the same run (above ``wall_s`` only with more
than one thread). ``collect_ms`` / ``update_ms`` / ``eval_ms`` are the mean wall time per
iteration of ``Runner.collect``, ``learner.update`` and evaluation, timed inside that same loop;
``aten_calls_per_update`` counts the ATen operator events (views included) that the torch
profiler records for one update (the last warm-up one).

    PYTHONPATH=src taskset -c 0 python benchmarks/train_throughput.py
    PYTHONPATH=src python benchmarks/train_throughput.py --env ovcA7 --algo mac_niacc --json
    PYTHONPATH=src python benchmarks/train_throughput.py --env bp10 --precision fp32   # one precision only
    PYTHONPATH=src python benchmarks/train_throughput.py --env ovcA7 --device cuda --set train.eval_freq=80 --json
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
import tempfile
import time
from pathlib import Path

from macmarl.provenance import cpu_model

DEFAULT_ENVS = ("bp10", "ovcA7")


@contextlib.contextmanager
def timed_loop(count_update: int | None):
    """Time ``Runner.collect``, ``Runner.evaluate`` and every learner's ``update`` while active;
    profile update number ``count_update`` (1-based) for its ATen event count."""
    from torch.profiler import ProfilerActivity, profile

    from macmarl.algorithms.learner import ActorCriticLearner
    from macmarl.algorithms.td_learner import MacroTDLearner
    from macmarl.runner import Runner

    totals = {"collect": 0.0, "evaluate": 0.0, "update": 0.0, "updates": 0, "aten_calls": None,
              "counted_steps": 0, "evaluations": 0}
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
            if key == "collect":
                totals["counted_steps"] += out.counted_steps  # what the trainer adds to its counter
            elif key == "evaluate":
                totals["evaluations"] += 1
            return out
        return timed

    for cls, name, fn in saved:
        setattr(cls, name, wrap(fn, "update" if name == "update" else name))
    try:
        yield totals
    finally:
        for cls, name, fn in saved:
            setattr(cls, name, fn)


def eval_period(cfg) -> int:
    """Training iterations per evaluation, as the trainer schedules them."""
    tf = int(cfg.train.train_freq)
    return max((int(cfg.train.eval_freq) - int(cfg.train.eval_freq) % tf) // tf, 1)


def measure(env: str, precision: str, iterations: int, collection: str, warmup: int,
            threads: int = 1, algo: str = "acac", device: str = "cpu", extra: tuple[str, ...] = ()) -> dict[str, float]:
    """One timed run of at least ``iterations`` iterations, rounded up to whole evaluation periods."""
    from macmarl.train import compose_config
    from macmarl.trainer import run_training

    overrides = [f"env={env}", f"algo={algo}", "logger=disabled", "logger.progress=none", f"train.collection={collection}",
                 "total_timesteps=1000000000000", "train.checkpoint_every=0", f"train.torch_threads={threads}"]
    if precision != "fp32":  # the default; left out, the script also times trees that predate the setting
        overrides.append(f"train.precision={precision}")
    if device != "cpu":  # the learner's device (collection stays on the CPU)
        overrides.append(f"train.device={device}")
    overrides += list(extra)
    warm = compose_config(overrides + [f"train.max_iterations={warmup}"])
    period = eval_period(warm)
    iterations = -(-iterations // period) * period
    cfg = compose_config(overrides + [f"train.max_iterations={iterations}"])
    with tempfile.TemporaryDirectory() as tmp:
        with timed_loop(count_update=warmup) as counted:
            run_training(warm, Path(tmp) / "warmup")  # JIT compilation and imports outside the timing
        with timed_loop(count_update=None) as t:
            t0, c0 = time.perf_counter(), time.process_time()
            res = run_training(cfg, Path(tmp) / "run")
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    if t["counted_steps"] != res.timesteps:  # the run ends at an evaluation, where the trainer's timesteps catch up
        raise RuntimeError(f"counted {t['counted_steps']} steps, the trainer {res.timesteps}")
    its = max(res.iterations, 1)
    return {"micro_steps_per_s": res.env_steps / wall, "counted_steps_per_s": t["counted_steps"] / wall,
            "wall_s": wall, "cpu_s": cpu, "iterations": res.iterations, "evaluations": t["evaluations"],
            "env_steps": res.env_steps, "counted_steps": t["counted_steps"], "torch_threads": threads,
            "collect_ms": 1e3 * t["collect"] / its, "update_ms": 1e3 * t["update"] / its,
            "eval_ms": 1e3 * t["evaluate"] / its, "aten_calls_per_update": counted["aten_calls"]}


def recommended_precision(runs: dict[str, dict]) -> str:
    """The measured precision with the most micro-steps per second (bf16 is never recommended
    unmeasured: on narrow networks its casts cost more than its products save)."""
    return max(runs, key=lambda p: runs[p]["micro_steps_per_s"])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--env", action="append", help="env name (repeatable); default bp10 and ovcA7")
    parser.add_argument("--algo", default="acac", help="algorithm config (conf/algo), e.g. mac_niacc, mac_iaicc")
    parser.add_argument("--iterations", type=int, default=150,
                        help="training iterations to time (rounded up to whole evaluation periods)")
    parser.add_argument("--warmup", type=int, default=6, help="untimed iterations run first (>= 1)")
    parser.add_argument("--collection", default="faithful", choices=("faithful", "continuous"))
    parser.add_argument("--threads", type=int, default=1, help="torch threads of the run (train.torch_threads)")
    parser.add_argument("--precision", action="append", choices=("fp32", "bf16"),
                        help="learner precision (repeatable); default fp32 and, where supported, bf16")
    parser.add_argument("--device", default="cpu", choices=("cpu", "cuda"), help="the learner's device (train.device)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="a further config override (repeatable), e.g. train.eval_freq=80 for shorter runs")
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
    if args.device == "cuda" and not torch.cuda.is_available():
        parser.error("--device cuda: this torch sees no CUDA device")
    bf16_ok, bf16_why = bf16_support(torch.device(args.device))
    precisions = args.precision or (["fp32", "bf16"] if bf16_ok else ["fp32"])
    if "bf16" in precisions and not bf16_ok:
        parser.error(f"--precision bf16: {bf16_why}")
    machine = {"cpu": cpu_model(), "bf16_support": bf16_why if bf16_ok else f"none ({bf16_why})",
               "algo": args.algo, "device": args.device}
    runs = {env: {p: measure(env, p, args.iterations, args.collection, args.warmup, args.threads, args.algo,
                             args.device, tuple(args.set))
                  for p in precisions} for env in envs}
    best = {env: recommended_precision(r) for env, r in runs.items()}
    if args.json:  # env -> measure -> precision (the machine's lines as plain values)
        print(json.dumps({env: {**machine, "recommended_precision": best[env],
                                **{k: {p: r[p][k] for p in precisions} for k in r[precisions[0]]}}
                          for env, r in runs.items()}, indent=2))
        return 0
    print(f"CPU: {machine['cpu']}; learner on {args.device}; bf16: {machine['bf16_support']}; "
          f"{args.threads} torch thread(s); algo {args.algo}; rates per wall-clock second, evaluations included in proportion")
    print(f"{'env':10s} {'precision':9s} {'micro steps/s':>14s} {'counted/s':>10s} {'collect ms':>11s} "
          f"{'update ms':>10s} {'eval ms':>8s} {'ATen/update':>12s} {'wall s':>7s} {'cpu s':>7s} {'iters':>6s} "
          f"{'evals':>6s}")
    for env, r in runs.items():
        for p in precisions:
            m = r[p]
            print(f"{env:10s} {p:9s} {m['micro_steps_per_s']:14.0f} {m['counted_steps_per_s']:10.0f} "
                  f"{m['collect_ms']:11.1f} {m['update_ms']:10.1f} {m['eval_ms']:8.1f} "
                  f"{m['aten_calls_per_update']:12d} {m['wall_s']:7.1f} {m['cpu_s']:7.1f} {m['iterations']:6d} "
                  f"{m['evaluations']:6d}")
        print(f"{env}: recommended precision on this {'CPU' if args.device == 'cpu' else 'GPU'}: {best[env]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
