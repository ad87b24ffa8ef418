# @package _global_
# BoxPushing 6x6 (micro-actions): the spec's section 9.1 row (section 8 for micro envs), ACAC values.
env:
  name: bp6_micro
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
