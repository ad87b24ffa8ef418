# @package _global_
# Overcooked 7x7 rows of the spec's section 9.1, ACAC values, shared by ovcA7/B7/C7 and their Rand
# versions; _overcooked7_micro.yaml and _overcooked11.yaml start from them. Each env file names its
# map and sets what differs. The algo file is applied after this one, so an algorithm may pin any of
# these values.
env:
  max_len: 200
  gamma: 0.99
total_timesteps: 20000000
train:
  n_env: 8
  train_freq: 8
  eval_freq: 200
  eval_num_epi: 20
algo:
  clip_ratio: 0.01
  n_epochs: 5
  c_target_update_freq: 32
  eps_start: 1.0
  eps_end: 0.05
  eps_stable_at: 20000
  actor_mlp: [32, 32]
  actor_rnn: 32
  critic_mlp: [128, 64]
  critic_rnn: 64
