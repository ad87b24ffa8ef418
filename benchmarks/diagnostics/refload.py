"""Load the released ACAC code (LGAI-Research/acac) from a directory named on the command line.

Nothing of the reference is copied into this repository: these helpers put its checkout on
``sys.path`` and build its objects the way its launcher ``scripts/acac_main.py`` does (its
default.json, then ``params/alg/acac.json``, then ``params/env/<env>.json``, then our
overrides; seeding as the launcher, which leaves seed 0 unseeded). They also put this
repository's ``src/`` on the path, so one interpreter holds both implementations; run them
with a Python that has the reference's requirements (gym 0.22, numpy < 2, transformers) plus
this project's (numba, omegaconf, hydra-core, gymnasium, pettingzoo).
"""

from __future__ import annotations

import argparse
import json
import random
import sys
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[2]


def add_paths(ref: str | Path, ours: str | Path | None = None) -> Path:
    """Make ``acac`` (the reference) and ``macmarl`` (ours: ``<ours>/src``, default this repository)
    importable; returns the reference root."""
    ref = Path(ref).resolve()
    if not (ref / "acac" / "acac_marl" / "cores" / "acac" / "learner_acac.py").is_file():
        raise SystemExit(f"--ref {ref}: not a checkout of LGAI-Research/acac (acac/acac_marl/cores/acac missing)")
    src = (Path(ours).resolve() if ours else REPO) / "src"
    if not (src / "macmarl" / "learner.py").exists() and not (src / "macmarl" / "algorithms").is_dir():
        raise SystemExit(f"--ours {src.parent}: no src/macmarl there")
    for p in (str(src), str(ref / "scripts"), str(ref)):
        if p not in sys.path:
            sys.path.insert(0, p)
    return ref


def reference_args(ref: Path, env_name: str, seed: int, **overrides: Any) -> argparse.Namespace:
    """The launcher's argument namespace for ``--alg_name acac --env_name <env> --seed <seed>``."""
    from params.utils import merge_params  # the reference's own merge (default <- alg <- env <- command line)

    default = json.loads((ref / "scripts" / "params" / "default.json").read_text())
    unknown = sorted(set(overrides) - set(default))
    if unknown:
        raise SystemExit(f"unknown reference parameters {unknown}")
    cmd = argparse.Namespace(alg_name="acac", env_name=env_name, seed=seed, device="cpu", duplicate=False,
                             wandb=False, wandb_project="acac_marl", **overrides)
    args = merge_params(cmd, default)
    # acac_main.main's adjustments before building the model
    if args.share_encoder:
        args.a_mlp_layer_size[0] = args.c_mlp_layer_size[0]
        args.a_rnn_layer_size = args.c_rnn_layer_size
        args.time_emb_actor = args.time_emb_actor or args.time_emb
    if args.time_emb_actor:
        args.time_emb = True
    return args


def seed_like_launcher(seed: int) -> None:
    """``acac_main.main`` seeds only ``if args.seed:`` (seed 0 stays unseeded, spec quirk 14)."""
    import numpy as np
    import torch

    if seed:
        random.seed(seed)
        np.random.seed(seed)
        torch.manual_seed(seed)


def make_env(args: argparse.Namespace):
    """The reference env of ``args`` (gym registration from ``acac.env``), as the launcher makes it."""
    import gym

    import acac.env  # noqa: F401  (registers BP-MA-v0 and the Overcooked ids)
    from params.utils import get_env_params, make_env_name

    env = gym.make(args.env_id, **get_env_params(args))
    args.env_name = make_env_name(args)
    args.save_dir = str(Path(args.exp_name) / args.env_name)
    return env


def build_reference(ref: Path, env_name: str, seed: int, **overrides: Any):
    """``(algorithm, args)``: the reference's ``AgentCentricActorCritic`` for ``env_name``, seeded as
    the launcher seeds it. Its env runner forks ``n_env`` worker processes; call
    ``algo.envs_runner.close()`` when done."""
    from acac.acac_marl.algs import ACAC

    args = reference_args(ref, env_name, seed, **overrides)
    seed_like_launcher(seed)
    env = make_env(args)
    if args.env_id.startswith("Overcooked-MA"):
        raise SystemExit("these diagnostics drive BoxPushing only")
    return ACAC(env, **vars(args)), args
