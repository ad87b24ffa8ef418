"""``macmarl-eval``: evaluate, watch and picture a trained team (or a random one).

    macmarl-eval runs/acac/bp10/seed3                      # its best checkpoint, 100 fresh episodes
    macmarl-eval runs/acac/bp10/seed3 --checkpoint last --episodes 500 --json
    macmarl-eval path/to/best.pt --gif team.gif --timeline team.png
    macmarl-eval --zoo acac/bp10 --ansi                    # a shipped policy, played in the terminal
    macmarl-eval --env bp10 --random --timeline t.png      # no checkpoint: a uniformly random team

The source is a run directory (``--checkpoint best`` (default; ``last`` when the run has no
``best.pt``), ``last`` or a path), a checkpoint file, a zoo entry (``--zoo algo/env``) or
``--env NAME --random``. Evaluation follows the paper's protocol: actions sampled from the
policy at eps = 0 (``--greedy``: the most likely action), ``--episodes N`` episodes on fresh env
seeds (episode ``i`` starts from ``reset(seed=S + i)``, ``S = --seed``, by default
:data:`EVAL_SEED`, which no training run draws), each episode counted once. It prints the mean
return, its standard error, a 95% confidence interval (normal approximation, mean +- 1.96 SE),
min/max and, on BoxPushing, the episodes solved (return at least the near-optimal threshold of
:data:`macmarl.reporting.stats.SOLVED_THRESHOLDS`); ``--json`` prints the same as JSON.

``--gif PATH`` (the env's ``rgb_array`` frames, captioned), ``--ansi`` (the text map, in the
terminal) and ``--timeline PATH.png`` (:func:`macmarl.viz.timeline`) show one episode from seed
``S``. Nothing is written into the run directory unless asked: ``--out DIR`` writes
``eval.json`` there. Bad input gets one line naming the problem and exit status 2.

Checkpoint files are loaded with ``torch.load(weights_only=True)``, which runs no code: a file
that pickles Python objects (one not written by this macmarl version, or one made to run code)
is refused unless ``--trust-file`` is given.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path
from typing import Any, Sequence

import numpy as np

import macmarl_envs
from macmarl.atomic import atomic_write_json
from macmarl.playback import evaluate_episodes, play_episode
from macmarl.policy import PolicyError, RandomPolicy, TeamPolicy, load_policy
from macmarl.reporting.stats import SOLVED_THRESHOLDS

EVAL_SEED = 2_000_003  # beyond every training (seed + b) and in-training evaluation (seed + 1_000_003 + b) seed
CHECKPOINTS = ("best", "last")


class EvalError(ValueError):
    """Input macmarl-eval cannot use (the message names the problem)."""


def summarize(returns: np.ndarray, env: str) -> dict[str, Any]:
    """Mean, SE, 95% CI, min/max of ``returns`` and, where ``env`` has a threshold, the episodes solved."""
    returns = np.asarray(returns, dtype=np.float64)
    n = int(returns.size)
    mean = float(returns.mean())
    spread = float(returns.max() - returns.min())
    # Identical returns (a solved BoxPushing team) have SE 0, not the 1e-14 of float rounding.
    se = float(returns.std(ddof=1) / math.sqrt(n)) if n > 1 and spread > 1e-9 else 0.0
    task = env.removesuffix("_micro")
    threshold = SOLVED_THRESHOLDS.get(task)
    # The same tolerance as the report: a return of 299.3 logged as 299.29999999 counts as solved.
    solved = int((returns >= threshold - 1e-9).sum()) if threshold is not None else None
    return {"episodes": n, "mean": mean, "se": se, "ci95": [mean - 1.96 * se, mean + 1.96 * se],
            "min": float(returns.min()), "max": float(returns.max()), "solved": solved,
            "solved_threshold": threshold}


# ---------------------------------------------------------------------------------------- sources
def checkpoint_in(run_dir: Path, which: str | None) -> Path:
    """The checkpoint file of ``run_dir`` that ``--checkpoint which`` names."""
    ckpts = run_dir / "checkpoints"
    if which is None:
        for name in CHECKPOINTS:
            if (ckpts / f"{name}.pt").is_file():
                return ckpts / f"{name}.pt"
        raise EvalError(f"{run_dir} has no checkpoint (neither checkpoints/best.pt nor checkpoints/last.pt); "
                        "is it a run directory of macmarl-train?")
    if which in CHECKPOINTS:
        path = ckpts / f"{which}.pt"
        if not path.is_file():
            other = [n for n in CHECKPOINTS if (ckpts / f"{n}.pt").is_file()]
            hint = f"; it has {other[0]}.pt: --checkpoint {other[0]}" if other else ""
            raise EvalError(f"{run_dir} has no checkpoints/{which}.pt{hint}")
        return path
    return Path(which)


def _env_options(policy: TeamPolicy) -> tuple[int | None, dict[str, Any]]:
    """(max_cycles, env kwargs) the policy was trained with (none for a random team)."""
    meta = getattr(policy, "info", {}).get("env_config")
    if meta is None:
        return None, {}
    return int(meta["max_len"]), dict(meta.get("kwargs") or {})


def resolve_policy(args: argparse.Namespace) -> tuple[TeamPolicy, str]:
    """The team to evaluate and a line saying what it is."""
    seed = args.seed
    if args.zoo:
        from macmarl import zoo

        policy = zoo.load(args.zoo, greedy=args.greedy, seed=seed)
        entry = policy.info
        desc = (f"zoo {args.zoo} (trained {entry.get('timesteps', '?')} timesteps, {entry.get('code', '?')}; "
                f"recorded return {entry['eval']['mean']:.2f} +- {entry['eval']['se']:.2f} SE)")
    elif args.random:
        if not args.env:
            raise EvalError("--random needs --env NAME")
        core = _make_vec(args.env, None, {})
        policy = RandomPolicy(args.env, core.n_agents, core.obs_dim, core.n_actions, seed=seed)
        desc = "a uniformly random team (each ready agent draws one of its available macro-actions)"
    elif args.source is not None:
        source = Path(args.source)
        if source.is_dir():
            path = checkpoint_in(source, args.checkpoint)
        elif source.exists():
            if args.checkpoint is not None and args.checkpoint not in CHECKPOINTS:
                raise EvalError("give either a checkpoint file or --checkpoint PATH, not both")
            path = source
        else:
            raise EvalError(f"{source}: no such run directory or checkpoint file")
        policy = load_policy(path, greedy=args.greedy, seed=seed, trust=args.trust_file)
        at = policy.info.get("timesteps")
        detail = f"; its evaluation at {at} timesteps returned {policy.info['return_mean']:.2f}" if at is not None else ""
        desc = f"{policy.info['algo']} checkpoint {path}{detail}"
    else:
        raise EvalError("nothing to evaluate: give a run directory or checkpoint, --zoo ALGO/ENV, or --env NAME --random")
    if args.env and args.env != policy.env:
        raise EvalError(f"the policy was trained on {policy.env}, not {args.env}; a team only plays the env it "
                        "was trained on")
    if policy.env not in macmarl_envs.list_envs():
        raise EvalError(f"the policy was trained on {policy.env!r}, which is not a registered macmarl env "
                        f"(known: {', '.join(macmarl_envs.list_envs())})")
    return policy, desc


def _make_vec(env: str, max_cycles: int | None, kwargs: dict[str, Any]) -> Any:
    """One copy of ``env`` built as the policy's episodes will be; :class:`EvalError` when it cannot be."""
    try:
        return macmarl_envs.make_vec(env, **kwargs, **({"max_cycles": max_cycles} if max_cycles else {}))
    except (ValueError, TypeError) as exc:
        raise EvalError(f"cannot build env {env} with the options {kwargs}: {exc}") from None


def _check_shapes(policy: TeamPolicy, core: Any) -> None:
    """The env must still have the observation and action sizes the actor was trained for."""
    have, want = (core.n_agents, core.obs_dim, core.n_actions), (policy.n_agents, policy.obs_dim, policy.n_actions)
    if have != want:
        raise EvalError(f"the policy was trained on {policy.env} with (agents, obs size, actions) {want}, but this "
                        f"macmarl version's {policy.env} has {have}: an incompatible code version")


# ---------------------------------------------------------------------------------------- output
def _text(summary: dict[str, Any], desc: str, env: str, actions: str, seed: int) -> str:
    s = summary
    lines = [
        f"macmarl-eval: {env}, {desc}",
        f"{s['episodes']} episodes on env seeds {seed}..{seed + s['episodes'] - 1}, {actions}",
        f"return  mean {s['mean']:.3f}  SE {s['se']:.3f}  95% CI [{s['ci95'][0]:.3f}, {s['ci95'][1]:.3f}]  "
        f"min {s['min']:.3f}  max {s['max']:.3f}",
    ]
    if s["solved"] is not None:
        lines.append(f"solved  {s['solved']}/{s['episodes']} episodes (return >= {s['solved_threshold']:g}, "
                     f"near-optimal on {env.removesuffix('_micro')})")
    return "\n".join(lines)


def _play_terminal(pages: list[str], fps: float, stream: Any) -> None:
    live = stream.isatty()
    for page in pages:
        if live:
            stream.write("\x1b[2J\x1b[H")
        stream.write(page + "\n\n")
        stream.flush()
        if live:
            time.sleep(1.0 / fps)


def _check_rgb(env: Any) -> None:
    modes = env.metadata.get("render_modes", [])
    frame = None
    if "rgb_array" in modes:
        try:
            frame = env.core.render_frame(0, "rgb_array")
        except (NotImplementedError, ValueError, KeyError, TypeError):
            frame = None
    if not (isinstance(frame, np.ndarray) and frame.ndim == 3 and frame.shape[2] == 3):
        raise EvalError(f"env {env.core.name} has no rgb_array rendering; --gif needs it (try --ansi or --timeline)")


def show_episode(policy: TeamPolicy, args: argparse.Namespace, max_cycles: int | None,
                 kwargs: dict[str, Any]) -> dict[str, Any]:
    """Play one episode from seed ``args.seed`` and write/show what was asked; returns its facts."""
    from macmarl import viz

    env = macmarl_envs.make(policy.env, **kwargs, **({"max_cycles": max_cycles} if max_cycles else {}))
    modes = []
    if args.gif:
        env.reset(seed=args.seed)
        _check_rgb(env)
        modes.append("rgb_array")
    if args.ansi:
        modes.append("ansi")
    policy.reset(seed=args.seed)
    episode = play_episode(env, policy, args.seed, render=modes)
    shown: dict[str, Any] = {"seed": args.seed, "length": episode.length, "return": episode.total_return}
    if args.ansi:
        _play_terminal(viz.ansi_pages(episode), args.fps, sys.stderr if args.json else sys.stdout)
    if args.gif:
        _parent(args.gif)
        shown["gif"] = str(args.gif)
        shown["gif_frames"] = viz.save_gif(episode, str(args.gif), fps=args.fps)
    if args.timeline:
        _parent(args.timeline)
        viz.save_timeline(episode, str(args.timeline))
        shown["timeline"] = str(args.timeline)
    return shown


def _parent(path: Path) -> None:
    if not path.parent.is_dir():
        raise EvalError(f"{path}: directory {path.parent} does not exist")


# ---------------------------------------------------------------------------------------- CLI
def _parser() -> argparse.ArgumentParser:
    title, examples = __doc__.split("\n\n")[:2]
    parser = argparse.ArgumentParser(prog="macmarl-eval", formatter_class=argparse.RawDescriptionHelpFormatter,
                                     description=title.split(": ", 1)[1] + "\n\n" + examples,
                                     epilog="The protocol and the outputs: help(macmarl.eval).")
    add = parser.add_argument
    add("source", nargs="?", help="a run directory or a checkpoint file")
    add("--checkpoint", help="best (default; last when the run has none), last, or a checkpoint PATH")
    add("--zoo", metavar="ALGO/ENV", help="a shipped policy, e.g. acac/bp10 (macmarl.zoo.available())")
    add("--env", help="the env (with --random; else checked against the policy's)")
    add("--random", action="store_true", help="a uniformly random team instead of a trained one")
    add("--episodes", type=int, default=100, help="evaluation episodes (default 100; 0: none, only pictures)")
    add("--seed", type=int, default=EVAL_SEED, help=f"first env seed; also seeds the action sampling (default {EVAL_SEED})")
    add("--greedy", action="store_true", help="take each agent's most likely action instead of sampling")
    add("--json", action="store_true", help="print the results as one JSON object")
    add("--gif", type=Path, metavar="PATH", help="write a captioned GIF of one episode (needs rgb_array)")
    add("--ansi", action="store_true", help="play one episode in the terminal (text map)")
    add("--fps", type=float, default=4.0, help="frames per second of --gif and --ansi (default 4)")
    add("--timeline", type=Path, metavar="PATH", help="draw the macro-action timeline of one episode (PNG)")
    add("--out", type=Path, metavar="DIR", help="also write eval.json into DIR")
    add("--trust-file", action="store_true",
        help="load a checkpoint that pickles Python objects (which can run code); only for files you trust")
    return parser


def run(args: argparse.Namespace) -> dict[str, Any]:
    """Everything ``macmarl-eval`` computes for parsed ``args``, as the JSON object it prints (the line
    describing the policy under ``"policy"``); raises :class:`EvalError` on bad input."""
    if args.episodes < 0:
        raise EvalError(f"--episodes must be >= 0, got {args.episodes}")
    if args.fps <= 0:
        raise EvalError(f"--fps must be > 0, got {args.fps}")
    if args.episodes == 0 and not (args.gif or args.ansi or args.timeline):
        raise EvalError("--episodes 0 with nothing to show (--gif, --ansi or --timeline)")
    policy, desc = resolve_policy(args)
    max_cycles, kwargs = _env_options(policy)
    result: dict[str, Any] = {"env": policy.env, "policy": desc, "greedy": args.greedy, "seed": args.seed}
    _check_shapes(policy, _make_vec(policy.env, max_cycles, kwargs))
    if args.episodes:
        returns = evaluate_episodes(policy.env, policy, args.episodes, args.seed, max_cycles, kwargs)
        result.update(summarize(returns, policy.env), returns=returns.tolist())
    if args.gif or args.ansi or args.timeline:
        result["shown_episode"] = show_episode(policy, args, max_cycles, kwargs)
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        atomic_write_json(args.out / "eval.json", result)
        result["written"] = str(args.out / "eval.json")
    return result


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``macmarl-eval``; 0, or 2 with one line on stderr for bad input."""
    args = _parser().parse_args(argv)
    try:
        result = run(args)
    except (EvalError, PolicyError) as exc:
        print(f"macmarl-eval: error: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(result))
        return 0
    env, desc = result["env"], result["policy"]
    actions = "random actions" if args.random else "greedy actions" if args.greedy else "sampled actions, eps = 0"
    print(_text(result, desc, env, actions, args.seed) if args.episodes else f"macmarl-eval: {env}, {desc}")
    shown = result.get("shown_episode")
    if shown:
        files = [shown[k] for k in ("gif", "timeline") if k in shown]
        print(f"shown episode: seed {shown['seed']}, {shown['length']} micro-steps, return {shown['return']:.2f}"
              + (f"; wrote {', '.join(files)}" if files else ""))
    if "written" in result:
        print(f"wrote {result['written']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
