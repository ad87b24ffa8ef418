env:
  name: bp10
  max_len: 100
  gamma: 0.98
  kwargs: {}
algo:
  name: acac
  critic: agent_centric
  loss: ppo
  return_target: gae
  gae_lambda: 0.95
  lambda_mode: macro
  faithful_last_target: false
  n_step_td: 5
  advantage_at: start
  faithful_bootstrap_time: false
  clip_ratio: 0.05
  n_epochs: 2
  n_minibatch: 1
  a_lr: 0.0003
  c_lr: 0.0003
  grad_clip_norm: 0.0
  c_target_update_freq: 64
  eps_start: 1.0
  eps_end: 0.01
  eps_stable_at: 30000
  actor_mlp:
  - 32
  - 32
  actor_rnn: 32
  critic_mlp:
  - 32
  - 32
  critic_rnn: 32
  time_emb: true
  time_emb_actor: true
  time_emb_dim: 2
  use_actor_ln: true
  use_attention: true
  n_heads: 2
  attn_dropout: 0.1
  attn_positions: 1024
  critic_dropout_always: true
  value_head: mean_linear
  use_popart: true
  popart_beta: 0.99999
  duplicate: false
train:
  n_env: 32
  train_freq: 16
  collection: faithful
  eval_freq: 96
  eval_num_epi: 10
  checkpoint_every: 100
  torch_threads: 1
  deterministic: false
  max_iterations: 0
logger:
  wandb_mode: disabled
  wandb_project: macmarl
  wandb_group: ''
  progress: lines
experiment: default
seed: 0
total_timesteps: 500000
run_dir: ''
resume: false
overwrite: false
