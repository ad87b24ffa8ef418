# @package _global_
# A tiny run that finishes in seconds (tests, CI, checking an install), in runs/smoke/<algo>/<env>/seed<k>.
experiment: smoke
total_timesteps: 2000
train:
  n_env: 4
  train_freq: 4
  eval_freq: 8
  eval_num_epi: 4
  checkpoint_every: 5
logger:
  wandb_mode: disabled
# Its own run directory, so that checking an install never meets a real run's directory.
hydra:
  run:
    dir: ${macmarl.either:${run_dir},'runs/smoke/${algo.name}/${env.name}/seed${seed}'}
