"""Add a trained run to the policy zoo: ``python -m macmarl.zoo.build RUN_DIR``.

    python -m macmarl.zoo.build runs/acac/bp10/seed7                   # its final actor (last.pt)
    python -m macmarl.zoo.build runs/acac/ovcA7/seed0 --checkpoint best --episodes 200
    python -m macmarl.zoo.build --refresh acac/ovcA7 --run-dir benchmarks/results/overcooked7_bf16/runs/acac/ovcA7/seed0

Takes the run's actor (``--checkpoint last``, the default: the policy at the end of training;
or ``best``), evaluates it with ``macmarl-eval``'s protocol (``--episodes`` fresh seeds from
:data:`macmarl.eval.EVAL_SEED`, sampled at eps = 0) and writes ``<algo>_<env>.pt`` (actor
weights only) and ``<algo>_<env>.json`` (provenance and evaluation, see :mod:`macmarl.zoo`)
into ``--zoo-dir`` (default: this package's ``data/``, i.e. ``src/macmarl/zoo/data`` in a
checkout). An existing entry is replaced only with ``--replace``.

The provenance is what the files say, not the checkout at build time: ``checkpoint`` and
``timesteps`` are those of the file taken, ``train_command`` is the command that composes the
run's recorded config (:func:`command_from_config`), ``code`` is the code version the run
recorded (its ``status.json``, else the sweep's ``commands.jsonl`` line that launched it;
``null`` when neither says), ``built_from`` the checkout that built the entry. The evaluation
stores every episode's return, so the zoo test replays the same seeds and compares exactly.
``--refresh NAME`` evaluates a shipped entry's weights again (after a change of the sampling
code, say) and rewrites its JSON, keeping its provenance; with ``--run-dir`` it also reads the
code version from that run's record. The JSON is written atomically (:mod:`macmarl.atomic`).
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import shlex
import sys
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import yaml

from macmarl.atomic import atomic_write_json
from macmarl.checkpoint import save_checkpoint
from macmarl.eval import EVAL_SEED, EvalError, checkpoint_in, summarize
from macmarl.playback import evaluate_episodes
from macmarl.policy import PolicyError, actor_checkpoint, policy_from_payload, read_policy_file
from macmarl.provenance import code_version
from macmarl.reporting.csvio import read_columns
from macmarl.reporting.runs import RETURN_MEAN
from macmarl.reporting.stats import final_return, window_size

ZOO_DIR = Path(__file__).resolve().parent / "data"
NOT_IN_COMMAND = ("run_dir", "resume", "overwrite")  # where and how a start happens, not what it trains


def flat_config(tree: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """``tree`` as ``{"group.key": value}`` (what a command-line override names)."""
    out: dict[str, Any] = {}
    for key, value in tree.items():
        if isinstance(value, Mapping) and value:
            out.update(flat_config(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def _override_value(value: Any) -> str:
    return json.dumps(value, separators=(",", ":")) if not isinstance(value, str) else value


def command_from_config(config: Mapping[str, Any]) -> str:
    """The ``macmarl-train`` command whose composed config (today's defaults) is the recorded ``config``.

    It names env, algo, seed and experiment, then every setting whose recorded value differs
    from what those compose to; settings today's schema no longer has cannot be named and are
    left out, as are ``run_dir``, ``resume`` and ``overwrite``.
    """
    from omegaconf import OmegaConf

    from macmarl.train import compose_config

    flat = flat_config(config)
    head = [f"env={flat['env.name']}", f"algo={flat['algo.name']}", f"seed={flat['seed']}",
            f"experiment={flat.get('experiment', 'default')}"]
    composed = flat_config(OmegaConf.to_container(compose_config(head), resolve=True))
    open_groups = [k for k, v in composed.items() if v == {}]  # free-form dicts (env.kwargs): new keys take ++
    rest = []
    for key, value in flat.items():
        if key in NOT_IN_COMMAND or key in ("env.name", "algo.name", "seed", "experiment"):
            continue
        if key in composed and composed[key] != value:
            rest.append(f"{key}={_override_value(value)}")
        elif key not in composed and any(key.startswith(group + ".") for group in open_groups):
            rest.append(f"++{key}={_override_value(value)}")
    return shlex.join(["macmarl-train", *head, *rest])


def recorded_code(run_dir: Path) -> tuple[str | None, str]:
    """``(code version, where it was read)`` of the code that trained ``run_dir``, or ``(None, why not)``.

    Read from the run's ``status.json`` (the trainer records it), else from the last line of a
    sweep's ``commands.jsonl`` (in a directory above the run) whose command ran this directory.
    """
    try:
        status = json.loads((run_dir / "status.json").read_text())
    except (OSError, ValueError):
        status = {}
    if isinstance(status, dict) and status.get("code"):
        return str(status["code"]), _shown(run_dir / "status.json")
    target = run_dir.resolve().parts
    for directory in run_dir.resolve().parents:
        log = directory / "commands.jsonl"
        if not log.is_file():
            continue
        found = None
        for line in log.read_text().splitlines():
            try:
                record = json.loads(line)
                words = shlex.split(record["cmd"])
            except (ValueError, KeyError, TypeError):
                continue
            for word in words:
                if word.startswith("run_dir="):
                    parts = Path(word.removeprefix("run_dir=")).parts
                    if parts and target[-len(parts):] == parts and record.get("code"):
                        found = str(record["code"])
        if found:
            return found, _shown(log)
    return None, f"not recorded: neither {_shown(run_dir / 'status.json')} nor a sweep's commands.jsonl names it"


def _shown(path: Path) -> str:
    """``path`` relative to the working directory when below it (what a committed entry should name)."""
    try:
        return str(path.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def evaluation(policy: Any, episodes: int, seed: int) -> dict[str, Any]:
    """``macmarl-eval``'s protocol on ``policy``: the summary and every episode's return."""
    env_config = policy.info["env_config"]
    returns = evaluate_episodes(policy.env, policy, episodes, seed, int(env_config["max_len"]),
                                dict(env_config.get("kwargs") or {}))
    return {"seed": seed, "greedy": False, **summarize(returns, policy.env), "returns": returns.tolist(),
            "code": code_version()}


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
    ev = evaluation(policy, episodes, seed)
    trained = data["timesteps"] if "timesteps" in data else data.get("counters", {}).get("timesteps")
    zoo_dir.mkdir(parents=True, exist_ok=True)
    save_checkpoint(zoo_dir / f"{stem}.pt", actor_checkpoint(policy.actor, meta, config, int(trained or 0),
                                                             np.asarray(ev["returns"])))
    code, code_source = recorded_code(run_dir)
    entry = {
        "name": name, "algo": meta["algo"], "env": meta["env"], "seed": meta.get("seed"),
        "train_command": command_from_config(config),
        "source_run": run_dir.name, "checkpoint": checkpoint, "timesteps": trained,
        "code": code, "code_source": code_source, "built_from": code_version(),
        "created": datetime.date.today().isoformat(),
        "eval": ev, "training": training_final_return(run_dir), "config": config,
    }
    atomic_write_json(zoo_dir / f"{stem}.json", entry)
    return entry


def refresh_entry(name: str, zoo_dir: Path = ZOO_DIR, run_dir: Path | None = None) -> dict[str, Any]:
    """Evaluate the shipped entry ``name`` (``algo/env``) again with its recorded protocol and rewrite its
    JSON: the evaluation (every episode's return), ``train_command`` from its config and, with
    ``run_dir``, the code version that run recorded. The weights file is not touched."""
    stem = name.replace("/", "_")
    json_path = zoo_dir / f"{stem}.json"
    if not json_path.is_file():
        raise EvalError(f"{json_path}: no such zoo entry")
    entry = json.loads(json_path.read_text(encoding="utf-8"))
    data = read_policy_file(zoo_dir / f"{stem}.pt")
    if int(data["timesteps"]) != int(entry["timesteps"]):
        raise EvalError(f"{json_path} says {entry['timesteps']} timesteps, its weights file {data['timesteps']}")
    policy = policy_from_payload(data, seed=int(entry["eval"]["seed"]), source=str(zoo_dir / f"{stem}.pt"))
    entry["eval"] = evaluation(policy, int(entry["eval"]["episodes"]), int(entry["eval"]["seed"]))
    entry["train_command"] = command_from_config(entry["config"])
    if "built_from" not in entry:  # written before provenance was read from the run: "code" was the build's checkout
        entry["built_from"], entry["code"] = entry.get("code"), None
        entry["code_source"] = "not recorded: the entry was built before runs recorded their code version"
    if run_dir is not None:
        entry["code"], entry["code_source"] = recorded_code(run_dir)
        entry["training"] = training_final_return(run_dir)
    atomic_write_json(json_path, entry)
    return entry


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m macmarl.zoo.build", description=__doc__.split("\n\n")[0])
    parser.add_argument("run_dir", type=Path, nargs="?")
    parser.add_argument("--checkpoint", choices=("last", "best"), default="last")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=EVAL_SEED)
    parser.add_argument("--zoo-dir", type=Path, default=ZOO_DIR)
    parser.add_argument("--replace", action="store_true")
    parser.add_argument("--refresh", metavar="ALGO/ENV", help="evaluate a shipped entry again and rewrite its JSON")
    parser.add_argument("--run-dir", dest="source_dir", type=Path, help="with --refresh: the run it came from (its code version)")
    args = parser.parse_args(argv)
    if (args.run_dir is None) == (args.refresh is None):
        parser.error("give a RUN_DIR to add, or --refresh ALGO/ENV")
    try:
        if args.refresh:
            entry = refresh_entry(args.refresh, args.zoo_dir, args.source_dir)
        else:
            entry = add_entry(args.run_dir, args.checkpoint, args.episodes, args.seed, args.zoo_dir, args.replace)
    except (EvalError, PolicyError) as exc:
        print(f"macmarl.zoo.build: error: {exc}", file=sys.stderr)
        return 2
    ev = entry["eval"]
    print(f"{'refreshed' if args.refresh else 'added'} {entry['name']} in {args.zoo_dir}: return {ev['mean']:.3f} "
          f"+- {ev['se']:.3f} SE over {ev['episodes']} episodes"
          + (f", {ev['solved']} solved" if ev["solved"] is not None else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
