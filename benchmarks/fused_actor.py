"""How often the fused collection kernel draws another action than the torch path would.

``FusedActorStep`` (``macmarl/networks/fused_actor.py``) samples by inverse CDF from probabilities
that agree with ``StackedActor.step`` + the epsilon mixture to a few 1e-7, so a draw can differ
only when its uniform falls that close to a CDF boundary. This script runs real collections
(``Runner.collect`` with the env's paper actor sizes, train_freq episodes at a time) and, at every
fused call, recomputes the same step through torch (``StackedActor.step``, ``mixed_probs``, the
numpy cumsum draw on the same uniforms and hidden states) and counts the ready agents' draws
whose action differs, for untrained actors and for actors perturbed by ``--perturb`` N(0, 1).

    PYTHONPATH=src python benchmarks/fused_actor.py                       # bp10, ovcA7, ovcA11_N6
    PYTHONPATH=src python benchmarks/fused_actor.py --env ovcA7 --draws 20000 --json
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np
import torch


def torch_step(actor, obs, time, ready, mask, h, u, eps):
    """The torch path the kernel replaced: ``(actions [B, N], probs [N, B, A])``, ``-1`` for busy agents."""
    from macmarl.networks.actor import mixed_probs

    with torch.no_grad():
        logits, _ = actor.step(torch.from_numpy(obs).transpose(0, 1),
                               torch.from_numpy(time)[None].expand(actor.n_agents, -1), torch.from_numpy(h))
        m = None if mask is None else torch.from_numpy(mask.transpose(1, 0, 2) > 0)
        probs = mixed_probs(logits, eps, m).numpy()
    cdf = np.cumsum(probs, axis=-1)
    actions = np.minimum((cdf < (u * cdf[..., -1])[..., None]).sum(-1), actor.n_actions - 1).T
    return np.where(ready, actions, -1), probs


def compare(env: str, draws: int, perturb: float, eps: float, seed: int) -> dict:
    """Collect until ``draws`` ready-agent draws were compared; counts and the largest probability gap."""
    import macmarl_envs
    from macmarl.networks.actor import StackedActor
    from macmarl.runner import Runner
    from macmarl.train import compose_config

    cfg = compose_config([f"env={env}"])
    a = cfg.algo
    core = macmarl_envs.make_vec(cfg.env.name, num_envs=int(cfg.train.train_freq), max_cycles=int(cfg.env.max_len))
    core.reset(seed=seed)
    torch.manual_seed(seed)
    actor = StackedActor(core.n_agents, core.obs_dim, core.n_actions, tuple(a.actor_mlp), int(a.actor_rnn),
                         int(cfg.env.max_len), time_emb=bool(a.time_emb_actor), time_emb_dim=int(a.time_emb_dim),
                         layer_norm=bool(a.use_actor_ln))
    if perturb:
        with torch.no_grad():
            for p in actor.parameters():
                p.add_(perturb * torch.randn_like(p))
    runner = Runner(core, actor, np.random.default_rng(seed), float(cfg.env.gamma))
    fused = runner._fused
    step = fused.step
    seen = {"draws": 0, "differed": 0, "max_prob_gap": 0.0}

    def checked(obs, time, ready, mask, h, u, eps_):
        ref_actions, ref_probs = torch_step(actor, obs, time, ready, mask, h.copy(), u, eps_)
        actions = step(obs, time, ready, mask, h, u, eps_)
        on = ready.T
        seen["draws"] += int(ready.sum())
        seen["differed"] += int((actions != ref_actions)[ready].sum())
        if on.any():
            seen["max_prob_gap"] = max(seen["max_prob_gap"], float(np.abs(fused.probs[on] - ref_probs[on]).max()))
        return actions

    fused.step = checked
    while seen["draws"] < draws:
        runner.collect(int(cfg.train.train_freq), eps=eps)
    return {"env": env, "perturb": perturb, "eps": eps, **seen}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--env", action="append", help="env name (repeatable); default bp10, ovcA7, ovcA11_N6")
    parser.add_argument("--draws", type=int, default=100_000, help="ready-agent draws to compare per case")
    parser.add_argument("--perturb", type=float, action="append",
                        help="std of the N(0, 1) weight perturbation (repeatable); default 0 and 0.1")
    parser.add_argument("--eps", type=float, default=0.3, help="exploration eps of the collections")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    if args.draws < 1:
        parser.error(f"--draws must be >= 1, got {args.draws}")
    rows = [compare(env, args.draws, p, args.eps, args.seed)
            for env in args.env or ["bp10", "ovcA7", "ovcA11_N6"] for p in args.perturb or [0.0, 0.1]]
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    print(f"{'env':10s} {'perturb':>7s} {'draws':>8s} {'differed':>8s} {'max |p - p_torch|':>18s}")
    for r in rows:
        print(f"{r['env']:10s} {r['perturb']:7.2f} {r['draws']:8d} {r['differed']:8d} {r['max_prob_gap']:18.2e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
