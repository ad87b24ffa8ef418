# @package _global_
# MAPPO's own rows on every micro env (assumptions, docs/algorithms.md): they replace the
# ACAC values that env/<name>.yaml sets. The target critic is synced every iteration, so GAE
# bootstraps come from the current critic as in standard MAPPO.
algo:
  clip_ratio: 0.2
  n_epochs: 5
  eps_start: 0.0
  eps_end: 0.0
  c_target_update_freq: ${train.train_freq}
