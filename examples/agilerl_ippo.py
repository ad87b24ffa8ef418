"""AgileRL IPPO on a macmarl env through the ready-only view, with action masks.

AgileRL's convention for an inactive agent is to leave it out of the observation dict (its
vector env fills the gap with NaN and IPPO skips it), which is what ``ReadyOnlyParallelEnv``
does for busy agents. AgileRL 2.58's IPPO fails on every action mask its own vector env
produces (``if None in group_masks`` compares NumPy arrays with None); ``MaskedIPPO`` below
reads them with an identity test instead, and an agent absent from a copy's infos (busy)
gets an all-ones mask there (its action is not used). IPPO also feeds the vector env's NaN
placeholder of an absent agent to its networks; ``MaskedIPPO`` sets the placeholder that
AgileRL's MADDPG uses (-1), and its ``learn`` (which has no placeholder step) gets the absent
agents' NaN rows filled (placeholder observation, reward 0, not done). AgileRL's on-policy loop
still stores a row for every agent at every step, so its IPPO batch is not macro-level: the
view removes busy agents from the env side only. What IPPO trains on, then: about 60% of its
rows are placeholders of busy agents (measured on bp6 in the check of issue 25), a
macro-action's summed reward arrives on the step where the agent is ready again and AgileRL
files it under that step's placeholder row (about 63% of the reward mass), and its GAE and loss
run over every row. Treat it as a demonstration of the route, not as macro-level IPPO::

    python examples/agilerl_ippo.py --env bp6 --steps 4000

Needs ``pip install -e '.[agilerl]'`` (AgileRL pins its own PettingZoo and pulls JAX; a
separate virtual environment keeps it apart from the rest).
"""

from __future__ import annotations

import argparse
from functools import partial

import torch


def _fill_nan(x, value=0.0):
    import numpy as np

    return np.nan_to_num(np.asarray(x, dtype=np.float64), nan=value).astype(np.asarray(x).dtype)


def _map(fn, per_agent):
    return {a: ([fn(x) for x in v] if isinstance(v, list) else fn(v)) for a, v in per_agent.items()}


def masked_ippo_class():
    """AgileRL's IPPO with action masks read from NumPy arrays (the form its vector env gives)."""
    import numpy as np
    import torch
    from agilerl.algorithms import IPPO

    class MaskedIPPO(IPPO):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            # IPPO keeps the NaN its vector env writes for an absent agent (placeholder None) and
            # samples from NaN logits; MADDPG's placeholder (-1) is the library's own fix.
            self.placeholder_value = -1.0

        def learn(self, experiences):
            # learn() has no placeholder step: absent agents' rows hold NaN observations, rewards
            # and dones. Give them the placeholder observation, reward 0 and not-done.
            obs, actions, log_probs, rewards, dones, values, next_obs, next_done = experiences
            fill = partial(_fill_nan, value=self.placeholder_value)
            return super().learn((_map(fill, obs), actions, log_probs, _map(_fill_nan, rewards),
                                  _map(_fill_nan, dones), values, _map(fill, next_obs), _map(_fill_nan, next_done)))

        def extract_action_masks(self, infos):
            masks = {}
            for agent_id in self.observation_space:
                info = infos.get(agent_id) if isinstance(infos, dict) else None
                mask = info.get("action_mask") if isinstance(info, dict) else None
                if mask is None:
                    masks[agent_id] = None
                    continue
                mask = np.asarray(mask, dtype=np.float32)
                mask[mask.sum(axis=-1) == 0] = 1.0  # a copy where the agent is busy: any action
                masks[agent_id] = torch.as_tensor(mask)
            return masks

    return MaskedIPPO


def make_env(name: str):
    import macmarl_envs
    from macmarl_envs.wrappers import ReadyOnlyParallelEnv

    return ReadyOnlyParallelEnv(macmarl_envs.make(name))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="bp6")
    parser.add_argument("--steps", type=int, default=4000, help="env steps (micro-steps, all copies)")
    parser.add_argument("--num-envs", type=int, default=2)
    parser.add_argument("--threads", type=int, default=1,
                        help="torch threads (default 1, as macmarl-train's train.torch_threads: small networks "
                             "run slower on more threads of a busy machine)")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)

    from agilerl.training.train_multi_agent_on_policy import train_multi_agent_on_policy
    from agilerl.vector.pz_async_vec_env import AsyncPettingZooVecEnv

    env = AsyncPettingZooVecEnv([partial(make_env, args.env) for _ in range(args.num_envs)])
    probe = make_env(args.env)
    agents = probe.possible_agents
    ippo = masked_ippo_class()(observation_spaces=[probe.observation_space(a) for a in agents],
                action_spaces=[probe.action_space(a) for a in agents], agent_ids=agents,
                learn_step=500, batch_size=250, lr=3e-4, gamma=0.98)
    _, fitnesses = train_multi_agent_on_policy(env, env_name=args.env, algo="IPPO", pop=[ippo],
                                               max_steps=args.steps, evo_steps=1000, eval_loop=2, verbose=True)
    print(f"finished {args.steps} env steps; fitness per evaluation: {fitnesses}")
    env.close()


if __name__ == "__main__":
    main()
