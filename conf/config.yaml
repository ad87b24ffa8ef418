# macmarl-train: ACAC on bp6 with the paper's hyperparameters unless told otherwise.
# Precedence: schema <- env (the spec's per-env rows: defaults an algorithm may pin) <- algo (its
# defining values) <- tuning/<algo>_<env> (optional per-pair rows) <- logger <- experiment preset (so
# `experiment=smoke` can switch wandb off) <- command line.
defaults:
  - experiment_schema
  # This file's own settings (the hydra: block below) come before the groups, so that a preset
  # can set them too (`experiment=smoke` has its own run directory).
  - _self_
  - env: bp6
  - algo: acac
  - optional tuning: ${algo}_${env}
  - logger: offline
  - experiment: default
  # A preset's per-env rows (experiment=paper: the Large maps start unchopped).
  - optional experiment/per_env: ${experiment}_${env}
  # --multirun jobs run in parallel on this machine (joblib, 2 jobs); hydra/launcher=slurm for a cluster.
  - override hydra/launcher: local
  # Hydra writes nothing into a run directory itself (see the hydra: block below).
  - override hydra/job_logging: console

# Every run writes into its own directory: runs/<algo>/<env>/seed<k>, or run_dir=... when given
# (then Hydra's files go there too), or a sweep's <date>/<algo>/<env>/seed<k>. Hydra's .hydra/
# files and train.log are written by the app once the trainer has accepted the start
# (macmarl.train.HydraRunFiles): a refused start leaves the directory as it was.
hydra:
  output_subdir: null
  run:
    dir: ${macmarl.either:${run_dir},'runs/${algo.name}/${env.name}/seed${seed}'}
  sweep:
    dir: multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${algo.name}/${env.name}/seed${seed}
  job:
    chdir: false
