# @package _global_
# Overcooked-Large 11x11 map A, 6 agents: the spec's section 9.1 row (section 8 for micro envs), ACAC values.
env:
  name: ovcA11_N6
  max_len: 400
  gamma: 0.995
total_timesteps: 200000000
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
