"""Env throughput: micro-steps per second of the PettingZoo view and of the batched core.

For every registered env (or the one given with ``--env``) this measures, with uniformly
random valid actions, the ParallelEnv (one env, dict interface, resets included) and the
batched core ``make_vec(name, num_envs=B)`` (auto-reset) at B = 1, 64 and 1024. Actions are
drawn in bulk before timing; envs with state-dependent action masks pick among the valid
actions per step with one vectorised argmax (included in the timing). The process pins
itself to one CPU core first, so numbers are per core.

    PYTHONPATH=src python benchmarks/env_throughput.py               # table, every env
    PYTHONPATH=src python benchmarks/env_throughput.py --env bp10 --seconds 2
    PYTHONPATH=src python benchmarks/env_throughput.py --json         # one JSON object

Target: the batched BoxPushing macro env at B=1024 runs >= 2,000,000 micro-steps/s.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from typing import Any

import numpy as np

import macmarl_envs
from macmarl_envs.core import VecEnvCore

BATCH_SIZES = (1, 64, 1024)
ACTION_BANK = 64  # pre-drawn joint actions, cycled through
# Targets of the batched cores at B=1024 (issues 2 and 3): env name prefix -> micro-steps/s.
TARGETS = {"bp": 2_000_000, "ovcA7": 300_000, "ovcA11_N6": 60_000}
TARGET_B = 1024


def pin_to_one_core(cpu: int | None) -> int:
    """Restrict this process to one CPU (the first allowed one unless ``cpu`` is given)."""
    allowed = sorted(os.sched_getaffinity(0))
    chosen = allowed[0] if cpu is None else cpu
    if chosen not in allowed:
        raise ValueError(f"--cpu {chosen} is not among the allowed CPUs {allowed}")
    os.sched_setaffinity(0, {chosen})
    return chosen


def has_dynamic_mask(core: VecEnvCore) -> bool:
    return type(core).action_mask is not VecEnvCore.action_mask


class ActionSource:
    """Uniformly random valid joint actions for ``[B, N]``, drawn in bulk."""

    def __init__(self, core: VecEnvCore, seed: int = 0):
        rng = np.random.default_rng(seed)
        shape = (ACTION_BANK, core.num_envs, core.n_agents)
        self.dynamic = has_dynamic_mask(core)
        self.ints = rng.integers(0, core.n_actions, size=shape)
        self.scores = rng.random(shape + (core.n_actions,)) if self.dynamic else None
        self.k = 0

    def next(self, mask_fn) -> np.ndarray:
        self.k = (self.k + 1) % ACTION_BANK
        if not self.dynamic:
            return self.ints[self.k]
        return (self.scores[self.k] * mask_fn()).argmax(axis=-1)


def timed_loop(step_once, seconds: float) -> tuple[int, float, float]:
    """Call ``step_once`` in blocks until ``seconds`` pass; returns (calls, wall s, CPU s).

    CPU seconds tell how much of the core this process really had: on a shared machine
    the wall-clock rate understates the per-core speed.
    """
    calls, block = 0, 16
    start, cpu_start = time.perf_counter(), time.process_time()
    while True:
        for _ in range(block):
            step_once()
        calls += block
        elapsed = time.perf_counter() - start
        if elapsed >= seconds:
            return calls, elapsed, time.process_time() - cpu_start


def rates(micro_steps: int, wall: float, cpu: float) -> dict[str, float]:
    return {
        "micro_steps_per_s": micro_steps / wall,
        "wall_s": wall,
        "cpu_s": cpu,
        "micro_steps_per_cpu_s": micro_steps / max(cpu, 1e-9),
    }


def measure_vec(name: str, num_envs: int, seconds: float) -> dict[str, float]:
    core = macmarl_envs.make_vec(name, num_envs=num_envs)
    core.reset(seed=0)
    actions = ActionSource(core)
    step_once = lambda: core.step(actions.next(core.action_mask))  # noqa: E731
    for _ in range(32):  # warm-up (and compilation, if any)
        step_once()
    calls, wall, cpu = timed_loop(step_once, seconds)
    return rates(calls * num_envs, wall, cpu)


def measure_parallel(name: str, seconds: float) -> dict[str, float]:
    env = macmarl_envs.make(name)
    _, infos = env.reset(seed=0)
    agents = env.possible_agents
    actions = ActionSource(env.core)
    state: dict[str, Any] = {"infos": infos}

    def step_once() -> None:
        if not env.agents:
            _, state["infos"] = env.reset()
        infos = state["infos"]
        picks = actions.next(lambda: np.stack([infos[a]["action_mask"] for a in agents])[None])[0]
        joint = {a: int(picks[i]) for i, a in enumerate(agents) if infos[a]["macro_ready"]}
        state["infos"] = env.step(joint)[4]

    for _ in range(32):
        step_once()
    calls, wall, cpu = timed_loop(step_once, seconds)
    return rates(calls, wall, cpu)


def measure_env(name: str, seconds: float, batch_sizes: tuple[int, ...]) -> dict[str, dict[str, float]]:
    results = {"parallel": measure_parallel(name, seconds)}
    for B in batch_sizes:
        results[f"vec_B{B}"] = measure_vec(name, B, seconds)
    return results


def print_table(results: dict[str, dict[str, dict[str, float]]], batch_sizes: tuple[int, ...], cpu: int) -> None:
    columns = ["parallel"] + [f"vec_B{B}" for B in batch_sizes]
    width = max(len(n) for n in results) + 2
    print(f"micro-steps per second (wall clock), pinned to one core (CPU {cpu}, os.sched_setaffinity), "
          "uniformly random valid actions")
    print("env".ljust(width) + "".join(c.rjust(14) for c in columns))
    for name, row in results.items():
        print(name.ljust(width) + "".join(f"{row[c]['micro_steps_per_s']:14,.0f}" for c in columns))
    share = min(r["cpu_s"] / r["wall_s"] for row in results.values() for r in row.values())
    if share < 0.9:
        print(f"note: the core was shared (this process got as little as {share:.0%} of it); "
              "--json also gives micro_steps_per_cpu_s")
    B = TARGET_B
    key = f"vec_B{B}"
    for name, row in results.items():
        target = next((t for prefix, t in TARGETS.items() if name.startswith(prefix)), None)
        if target is None or "micro" in name or key not in row:
            continue
        wall_rate, cpu_rate = row[key]["micro_steps_per_s"], row[key]["micro_steps_per_cpu_s"]
        verdict = "meets" if wall_rate >= target else "MISSES"
        print(f"{name} batched B={B}: {wall_rate:,.0f}/s wall ({cpu_rate:,.0f} per CPU-second) "
              f"{verdict} the target of {target:,}/s")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", choices=macmarl_envs.list_envs(), help="measure only this env")
    parser.add_argument("--seconds", type=float, default=1.0, help="time budget per measurement")
    parser.add_argument("--batch-sizes", type=int, nargs="+", default=list(BATCH_SIZES))
    parser.add_argument("--cpu", type=int, default=None, help="CPU to pin to (default: first allowed)")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    args = parser.parse_args(argv)
    if args.seconds <= 0:
        parser.error(f"--seconds must be > 0, got {args.seconds}")
    if any(B < 1 for B in args.batch_sizes):
        parser.error(f"--batch-sizes must be >= 1, got {args.batch_sizes}")
    cpu = pin_to_one_core(args.cpu)
    if args.json:  # stderr keeps stdout one JSON object; the table heading says it otherwise
        print(f"pinned to CPU {cpu} (os.sched_setaffinity)", file=sys.stderr)
    names = [args.env] if args.env else macmarl_envs.list_envs()
    batch_sizes = tuple(args.batch_sizes)
    results = {name: measure_env(name, args.seconds, batch_sizes) for name in names}
    if args.json:
        print(json.dumps(results))
    else:
        print_table(results, batch_sizes, cpu)
    return 0


if __name__ == "__main__":
    sys.exit(main())
