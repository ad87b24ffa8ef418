# Hydra's joblib launcher: the jobs of a multirun run in parallel processes on this machine.
#
#   macmarl-train --multirun hydra/launcher=local hydra.launcher.n_jobs=4 \
#       env=bp8,bp10 algo=acac,mac_niacc,mac_iaicc seed=0,1,2,3,4
#
# Each job is its own process (joblib's loky backend). The trainer sets its torch threads from
# `train.torch_threads`, 1 by default: one thread per job, so n_jobs jobs use n_jobs cores.
defaults:
  - joblib

n_jobs: 2                # jobs running at once (-1: one per CPU core)
verbose: 0
