"""RLlib PPO on a macmarl env through the ready-only view: one agent step per macro-action.

RLlib records a step for an agent only when the env returns its observation, and credits the
rewards in between to that next observation. ``ReadyOnlyParallelEnv`` returns observations
only for agents whose macro-action has ended, so RLlib learns from macro-level transitions
(about 0.4 agent steps per agent per micro-step on bp6 instead of 1)::

    python examples/rllib_ppo.py --env bp6 --iterations 5

Needs ``pip install -e '.[rllib]'`` (Ray's RLlib pins its own gymnasium; a separate
virtual environment keeps it apart from the rest). One shared policy for all agents.
"""

from __future__ import annotations

import argparse

import torch


def env_creator(config: dict):
    from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv

    import macmarl_envs
    from macmarl_envs.wrappers import ReadyOnlyParallelEnv

    return ParallelPettingZooEnv(ReadyOnlyParallelEnv(macmarl_envs.make(config.get("name", "bp6"))))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="bp6")
    parser.add_argument("--iterations", type=int, default=5)
    parser.add_argument("--batch", type=int, default=1000, help="env steps per iteration")
    parser.add_argument("--threads", type=int, default=1,
                        help="torch threads (default 1, as macmarl-train's train.torch_threads: small networks "
                             "run slower on more threads of a busy machine)")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)

    import ray
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.tune.registry import register_env

    ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False)
    register_env("macmarl_ready_only", env_creator)
    config = (
        PPOConfig()
        .environment("macmarl_ready_only", env_config={"name": args.env})
        .env_runners(num_env_runners=0)
        .multi_agent(policies={"shared"}, policy_mapping_fn=lambda agent_id, *a, **k: "shared")
        .training(train_batch_size_per_learner=args.batch, minibatch_size=250, num_epochs=4, lr=3e-4)
    )
    algo = config.build_algo()
    for i in range(args.iterations):
        result = algo.train()
        runners = result["env_runners"]
        print(f"iteration {i + 1}: env steps {runners['num_env_steps_sampled_lifetime']}, "
              f"agent steps {runners['num_agent_steps_sampled_lifetime']}, "
              f"episode return mean {runners.get('episode_return_mean', float('nan')):.2f}", flush=True)
    algo.stop()
    ray.shutdown()


if __name__ == "__main__":
    main()
