"""Train ACAC on MPE2's simple_spread with "go to landmark k" macro-actions.

MPE2 is not written here: ``MacroActionWrapper`` gives it macro-actions (options) and the
macmarl contract, ``ParallelEnvCore`` makes it a batched core, and the usual training loop
runs on it. Needs ``pip install -e '.[mpe]'``::

    python examples/train_mpe_macro.py --timesteps 30000      # writes runs/acac/mpe_spread3/seed0

It prints the return of uniformly random (masked) macro-actions first, as the bar to beat,
then trains as ``macmarl-train`` does (:func:`macmarl.train.train`: progress, ``train.log``, the
run directory ``runs/<algo>/<env>/seed<k>`` unless ``--run-dir`` names another). What it shows:
the route trains, and beats random macro-actions early; it is not a long learning curve. With
the defaults (30K steps, seed 0) ACAC's evaluation return was -17.8 at the first evaluation
(4.8K steps) and -16.9 ... -17.9 over the last four (10 episodes each): flat after the first
evaluation; random macro-actions give -21.7.
"""

from __future__ import annotations

import argparse
from functools import partial

import numpy as np

from macmarl_envs.adapter import ParallelEnvCore
from macmarl_envs.wrappers.mpe import spread_macro_env


def spread_config(timesteps: int, seed: int = 0, extra: tuple[str, ...] = ()):
    """The README's settings for an env of your own (bp6's hyperparameters, epsilon decayed over the
    first 10% of the run) with MPE's episode length and discount."""
    from macmarl.train import compose_config

    return compose_config(["experiment=custom_env", "env.name=mpe_spread3", "env.max_len=25", "env.gamma=0.99",
                           f"total_timesteps={timesteps}", f"seed={seed}", "logger=disabled", *extra])


def make_core(num_envs: int, n_agents: int = 3) -> ParallelEnvCore:
    return ParallelEnvCore(partial(spread_macro_env, N=n_agents), num_envs)


def random_macro_return(episodes: int = 20, seed: int = 0) -> float:
    """Mean team return of uniformly random available macro-actions."""
    rng = np.random.default_rng(seed)
    env = spread_macro_env()
    returns = []
    for ep in range(episodes):
        _, infos = env.reset(seed=seed + ep)
        total = 0.0
        while env.agents:
            actions = {a: int(rng.choice(np.flatnonzero(infos[a]["action_mask"])))
                       for a in env.agents if infos[a]["macro_ready"]}
            _, rewards, _, _, infos = env.step(actions)
            total += next(iter(rewards.values()))
        returns.append(total)
    return float(np.mean(returns))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--timesteps", type=int, default=30000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--run-dir", help="default: runs/<algo>/<env>/seed<k>, as macmarl-train")
    parser.add_argument("overrides", nargs="*", help="more config overrides, e.g. algo=mac_niacc")
    args = parser.parse_args()
    from macmarl.train import train

    print(f"random macro-actions: mean return {random_macro_return():.2f}")
    cfg = spread_config(args.timesteps, args.seed, tuple(args.overrides))
    train(cfg, args.run_dir or f"runs/{cfg.algo.name}/{cfg.env.name}/seed{cfg.seed}", make_core=make_core)


if __name__ == "__main__":
    main()
