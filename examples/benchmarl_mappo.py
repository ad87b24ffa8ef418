"""BenchMARL MAPPO on a macmarl env through ``macmarl.integrations.benchmarl.macmarl_task``.

    python examples/benchmarl_mappo.py --env bp6 --frames 12000

Needs BenchMARL (``pip install -e '.[benchmarl]'`` then ``pip install --no-deps benchmarl==1.5.2``,
which keeps torchvision out: see the README's "Use with other libraries"). Prints BenchMARL's
evaluation returns; MAPPO here trains on every micro-step, busy agent-steps included.
"""

from __future__ import annotations

import argparse
import tempfile

import torch

from benchmarl.algorithms import MappoConfig
from benchmarl.experiment import Experiment, ExperimentConfig
from benchmarl.models.mlp import MlpConfig

from macmarl.integrations.benchmarl import macmarl_task


def experiment(env: str, frames: int, seed: int = 0, folder: str | None = None) -> Experiment:
    config = ExperimentConfig.get_from_yaml()
    config.max_n_frames = frames
    config.on_policy_collected_frames_per_batch = 2000
    config.on_policy_n_envs_per_worker = 2
    config.on_policy_minibatch_size = 500
    config.on_policy_n_minibatch_iters = 4
    config.evaluation_interval = 4000
    config.evaluation_episodes = 4
    config.loggers = ["csv"]
    config.create_json = True
    config.render = False
    config.checkpoint_at_end = False
    config.save_folder = folder or tempfile.mkdtemp(prefix="benchmarl_")
    config.train_device = config.sampling_device = "cpu"
    config.prefer_continuous_actions = False
    return Experiment(task=macmarl_task(env), algorithm_config=MappoConfig.get_from_yaml(),
                      model_config=MlpConfig.get_from_yaml(), critic_model_config=MlpConfig.get_from_yaml(),
                      seed=seed, config=config)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="bp6")
    parser.add_argument("--frames", type=int, default=12000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--threads", type=int, default=1,
                        help="torch threads (default 1, as macmarl-train's train.torch_threads: small networks "
                             "run slower on more threads of a busy machine)")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    exp = experiment(args.env, args.frames, args.seed)
    exp.run()
    print(f"finished: {exp.total_frames} frames, results in {exp.folder_name}")


if __name__ == "__main__":
    main()
