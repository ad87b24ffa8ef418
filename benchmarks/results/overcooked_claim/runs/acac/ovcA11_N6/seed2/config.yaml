env:
  name: ovcA11_N6
  max_len: 400
  gamma: 0.995
  kwargs:
    unchopped_start: true
  entry_point: null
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
  clip_ratio: 0.01
  n_epochs: 5
  n_minibatch: 1
  a_lr: 0.0003
  c_lr: 0.0003
  grad_clip_norm: 0.0
  ent_coef: 0.0
  entropy_of: mixture
  c_target_update_freq: 32
  eps_start: 1.0
  eps_end: 0.05
  eps_stable_at: 20000
  actor_mlp:
  - 128
  - 64
  actor_rnn: 64
  critic_mlp:
  - 128
  - 64
  critic_rnn: 64
  time_emb: true
  time_emb_actor: true
  time_emb_dim: 2
  use_actor_ln: true
  actor_out_gain: 1.0
  novelty_coef: 0.0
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
  n_env: 8
  train_freq: 8
  collection: faithful
  eval_freq: 200
  eval_num_epi: 20
  checkpoint_every: 100
  torch_threads: 1
  deterministic: false
  max_iterations: 0
  precision: fp32
  device: cpu
  sampling_seed_offset: 0
logger:
  wandb_mode: disabled
  wandb_project: macmarl
  wandb_group: ''
  progress: lines
experiment: paper
seed: 2
total_timesteps: 10000000
run_dir: benchmarks/results/overcooked_claim/runs/acac/ovcA11_N6/seed2
resume: true
overwrite: false
