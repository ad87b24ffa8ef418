# macmarl-train: ACAC on bp6 with the paper's hyperparameters unless told otherwise.
# Precedence: schema <- algo <- env (the spec's per-env rows) <- tuning/<algo>_<env> (optional
# per-pair rows) <- logger <- experiment preset (so `experiment=smoke` can switch wandb off) <- command line.
defaults:
  - experiment_schema
  - algo: acac
  - env: bp6
  - optional tuning: ${algo}_${env}
  - logger: offline
  - experiment: default
  # --multirun jobs run in parallel on this machine (joblib, 2 jobs); hydra/launcher=slurm for a cluster.
  - override hydra/launcher: local
  - _self_

hydra:
  run:
    dir: runs/${env.name}/${algo.name}/seed${seed}
  sweep:
    dir: multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${algo.name}/${env.name}/seed${seed}
  job:
    chdir: false
