"""Add a trained run to the policy zoo: ``python -m macmarl.zoo.build RUN_DIR``.

    python -m macmarl.zoo.build runs/acac/bp10/seed7                   # its final actor (last.pt)
    python -m macmarl.zoo.build runs/acac/ovcA7/seed0 --checkpoint best --episodes 200

Takes the run's actor (``--checkpoint last``, the default: the policy at the end of training;
or ``best``), evaluates it with ``macmarl-eval``'s protocol (``--episodes`` fresh seeds from
:data:`macmarl.eval.EVAL_SEED`, sampled at eps = 0) and writes ``<algo>_<env>.pt`` (actor
weights only) and ``<algo>_<env>.json`` (provenance and evaluation, see :mod:`macmarl.zoo`)
into ``--zoo-dir`` (default: this package's ``data/``, i.e. ``src/macmarl/zoo/data`` in a
checkout). An existing entry is replaced only with ``--replace``.
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import subprocess
import sys
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import yaml

from macmarl.checkpoint import save_checkpoint
from macmarl.eval import EVAL_SEED, EvalError, checkpoint_in, summarize
from macmarl.playback import evaluate_episodes
from macmarl.policy import PolicyError, actor_checkpoint, policy_from_payload, read_policy_file
from macmarl.reporting.csvio import read_columns
from macmarl.reporting.runs import RETURN_MEAN
from macmarl.reporting.stats import final_return, window_size

ZOO_DIR = Path(__file__).resolve().parent / "data"
REPO = Path(__file__).resolve().parents[3]


def code_version() -> str:
    """``git describe --always --dirty`` of the checkout this module lives in, or ``unknown``."""
    try:
        out = subprocess.run(["git", "-C", str(REPO), "describe", "--always", "--dirty"], capture_output=True,
                             text=True, timeout=30, check=True)
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def training_final_return(run_dir: Path, last_frac: float = 0.05) -> dict[str, Any] | None:
    """The run's final return as the report computes it (mean of its last 5% of evaluations)."""
    metrics = run_dir / "metrics.csv"
    if not metrics.is_file():
        return None
    table = read_columns(metrics, required_numeric=[RETURN_MEAN], tolerate_partial_last_line=True)
    values = table.numeric[RETURN_MEAN]
    if not len(values):
        return None
    window = values[-window_size(len(values), last_frac):]
    se = float(np.std(window, ddof=1) / math.sqrt(len(window))) if len(window) > 1 else 0.0
    return {"final_return": final_return(values, last_frac), "se_over_last_evaluations": se,
            "evaluations_averaged": len(window)}


def add_entry(run_dir: Path, checkpoint: str = "last", episodes: int = 100, seed: int = EVAL_SEED,
              zoo_dir: Path = ZOO_DIR, replace: bool = False) -> dict[str, Any]:
    """Evaluate the run's actor and write its two zoo files; returns the metadata written."""
    path = checkpoint_in(run_dir, checkpoint)
    data = read_policy_file(path)
    meta = data["meta"]
    name = f"{meta['algo']}/{meta['env']}"
    stem = f"{meta['algo']}_{meta['env']}"
    if not replace and (zoo_dir / f"{stem}.json").exists():
        raise EvalError(f"the zoo already holds {name} ({zoo_dir / stem}.json); pass --replace to replace it")
    config_file = run_dir / "config.yaml"
    config = yaml.safe_load(config_file.read_text()) if config_file.is_file() else data.get("config", {})
    policy = policy_from_payload(data, seed=seed, source=str(path))
    returns = evaluate_episodes(policy.env, policy, episodes, seed, int(meta["env_config"]["max_len"]),
                                dict(meta["env_config"].get("kwargs") or {}))
    summary = summarize(returns, policy.env)
    trained = data["timesteps"] if "timesteps" in data else data.get("counters", {}).get("timesteps")
    zoo_dir.mkdir(parents=True, exist_ok=True)
    save_checkpoint(zoo_dir / f"{stem}.pt", actor_checkpoint(policy.actor, meta, config, int(trained or 0), returns))
    entry = {
        "name": name, "algo": meta["algo"], "env": meta["env"], "seed": meta.get("seed"),
        "train_command": f"macmarl-train env={meta['env']} algo={meta['algo']} seed={meta.get('seed')}",
        "source_run": run_dir.name, "checkpoint": checkpoint, "timesteps": trained,
        "code": code_version(), "created": datetime.date.today().isoformat(),
        "eval": {"seed": seed, "greedy": False, **summary},
        "training": training_final_return(run_dir), "config": config,
    }
    (zoo_dir / f"{stem}.json").write_text(json.dumps(entry, indent=2) + "\n", encoding="utf-8")
    return entry


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m macmarl.zoo.build", description=__doc__.split("\n\n")[0])
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--checkpoint", choices=("last", "best"), default="last")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=EVAL_SEED)
    parser.add_argument("--zoo-dir", type=Path, default=ZOO_DIR)
    parser.add_argument("--replace", action="store_true")
    args = parser.parse_args(argv)
    try:
        entry = add_entry(args.run_dir, args.checkpoint, args.episodes, args.seed, args.zoo_dir, args.replace)
    except (EvalError, PolicyError) as exc:
        print(f"macmarl.zoo.build: error: {exc}", file=sys.stderr)
        return 2
    ev = entry["eval"]
    print(f"added {entry['name']} to {args.zoo_dir}: return {ev['mean']:.3f} +- {ev['se']:.3f} SE over "
          f"{ev['episodes']} episodes" + (f", {ev['solved']} solved" if ev["solved"] is not None else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
