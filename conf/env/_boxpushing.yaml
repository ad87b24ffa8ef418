# @package _global_
# BoxPushing rows of the spec's section 9.1 (section 8 for micro envs), ACAC values, shared by
# bp6/bp8/bp10 and their _micro versions; each env file names its map and sets what differs.
# The algo file is applied after this one, so an algorithm may pin any of these values.
env:
  max_len: 100
  gamma: 0.98
total_timesteps: 500000
train:
  n_env: 32
  train_freq: 16
  eval_freq: 96
  eval_num_epi: 10
algo:
  clip_ratio: 0.05
  n_epochs: 2
  c_target_update_freq: 64
  eps_start: 1.0
  eps_end: 0.01
  eps_stable_at: 30000
  actor_mlp: [32, 32]
  actor_rnn: 32
  critic_mlp: [32, 32]
  critic_rnn: 32
