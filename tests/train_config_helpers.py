"""Compose the training config as the app does (for the training tests)."""

from macmarl.train import compose_config  # noqa: F401  (re-exported for the tests)

TINY = [
    "experiment=smoke", "logger=disabled", "logger.progress=none", "train.n_env=4", "train.train_freq=4",
    "train.eval_freq=8", "train.eval_num_epi=3", "algo.actor_mlp=[8,8]", "algo.actor_rnn=8",
    "algo.critic_mlp=[8,8]", "algo.critic_rnn=8", "algo.eps_stable_at=200", "algo.c_target_update_freq=8",
    "env.max_len=20", "total_timesteps=100000000",
]
