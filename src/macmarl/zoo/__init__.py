"""The policy zoo: trained teams shipped with macmarl, ready for a plain PettingZoo loop.

    >>> import macmarl_envs, macmarl.zoo
    >>> policy = macmarl.zoo.load("acac", "bp10")       # macmarl.zoo.available() lists the names
    >>> env = macmarl_envs.make("bp10")
    >>> obs, infos = env.reset(seed=0); policy.reset()
    >>> while env.agents:
    ...     obs, rewards, terminations, truncations, infos = env.step(policy.act(obs, infos))

Each entry is two package-data files in ``macmarl/zoo/data/``: ``<algo>_<env>.pt``, the actor
weights with what rebuilds the actor (an actor file, :func:`macmarl.policy.actor_checkpoint`),
and ``<algo>_<env>.json``: where it came from (the training run, which of its checkpoints
the weights are and at how many steps, the ``macmarl-train`` command that composes its resolved
config, the code version the run recorded, the config itself) and its evaluation (every
episode's return over fresh seeds, sampled actions at eps = 0, with mean, standard error,
min/max and episodes solved; the tests replay it exactly). ``macmarl-eval --zoo acac/bp10``
evaluates or renders an entry.

Adding an entry is one command on a finished run directory (see :mod:`macmarl.zoo.build`)::

    python -m macmarl.zoo.build runs/acac/ovcA7/seed0        # -> src/macmarl/zoo/data/acac_ovcA7.{pt,json}

The BoxPushing entries are ACAC runs with the paper's settings (500K steps) of seeds that
solved in ``benchmarks/results/boxpushing``. The Overcooked 7x7 entries take a longer run
(ACAC first passes 200 on ovcA7 / ovcB7 after about 4.7M / 4.5M steps; about an hour per 6M
steps on one core), then the same command::

    macmarl-train env=ovcA7 seed=0 total_timesteps=6000000 logger=disabled run_dir=runs/zoo/ovcA7 \
        && python -m macmarl.zoo.build runs/zoo/ovcA7
"""

from __future__ import annotations

import json
from importlib import resources
from typing import Any

from macmarl.policy import ActorPolicy, PolicyError, policy_from_payload, read_policy_file

DATA = "data"


def _data_dir() -> Any:
    return resources.files(__name__) / DATA


def available() -> list[str]:
    """Every shipped entry as ``"algo/env"``, sorted."""
    names = []
    data = _data_dir()
    for item in data.iterdir() if data.is_dir() else ():
        if item.name.endswith(".json"):
            names.append(json.loads(item.read_text(encoding="utf-8"))["name"])
    return sorted(names)


def _split(algo: str, env: str | None) -> tuple[str, str]:
    if env is None:
        algo, _, env = algo.partition("/")
    known = available()
    if f"{algo}/{env}" not in known:
        raise PolicyError(f"no zoo policy {algo}/{env}; the zoo holds {', '.join(known) or 'nothing'}")
    return algo, env


def info(algo: str, env: str | None = None) -> dict[str, Any]:
    """The metadata of an entry (``info("acac", "bp10")`` or ``info("acac/bp10")``)."""
    algo, env = _split(algo, env)
    return json.loads((_data_dir() / f"{algo}_{env}.json").read_text(encoding="utf-8"))


def load(algo: str, env: str | None = None, *, greedy: bool = False, seed: int | None = None) -> ActorPolicy:
    """The trained team ``algo`` on ``env`` (``load("acac", "bp10")`` or ``load("acac/bp10")``).

    ``seed`` seeds the action sampling; ``greedy=True`` takes the most likely action instead.
    """
    algo, env = _split(algo, env)
    meta = info(algo, env)
    with resources.as_file(_data_dir() / f"{algo}_{env}.pt") as path:
        data = read_policy_file(path)
    return policy_from_payload(data, greedy=greedy, seed=seed, source=f"zoo:{algo}/{env}", info=meta)


__all__ = ["available", "info", "load"]
