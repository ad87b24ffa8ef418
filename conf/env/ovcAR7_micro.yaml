# @package _global_
# Overcooked-Rand 7x7 map A (micro-actions): the spec's section 9.1 row (section 8 for micro envs), ACAC values.
env:
  name: ovcAR7_micro
  max_len: 200
  gamma: 0.99
total_timesteps: 40000000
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
  actor_mlp: [128, 64]
  actor_rnn: 64
  critic_mlp: [128, 64]
  critic_rnn: 64
