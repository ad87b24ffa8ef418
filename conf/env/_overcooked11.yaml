# @package _global_
# Overcooked-Large 11x11, 6 agents (spec section 9.1): the 7x7 rows with longer episodes, a longer
# horizon, a 200M budget and larger actors.
defaults:
  - _overcooked7
  - _self_
env:
  max_len: 400
  gamma: 0.995
total_timesteps: 200000000
algo:
  actor_mlp: [128, 64]
  actor_rnn: 64
