# @package _global_
# Starting settings for an env of your own (README, "Your own PettingZoo env"): the env file's
# hyperparameters (bp6 unless env= says otherwise) with an exploration schedule that spans a
# fraction of the run instead of the paper's fixed 30,000 episodes, so that a short run is not
# random throughout. eps_stable_at counts episodes: the episodes of env.max_len micro-steps that
# 10% of total_timesteps holds. Episodes that end earlier reach eps_end sooner.
experiment: custom_env
algo:
  eps_stable_at: ${macmarl.episodes_in:${total_timesteps},${env.max_len},0.1}
