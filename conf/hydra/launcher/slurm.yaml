# Hydra's submitit launcher on a Slurm cluster: a multirun becomes one Slurm job array.
#
#   macmarl-train --multirun hydra/launcher=slurm hydra.launcher.partition=cpu \
#       env=bp8,bp10 algo=acac,mac_niacc,mac_iaicc seed=0,1,2,3,4
#
# Each job writes its run directory exactly as a local run does. A job that is preempted or
# reaches its time limit gets submitit's signal `signal_delay_s` before the end; it is then
# requeued with `resume=true` added to its overrides (hydra_plugins.macmarl_launchers), so it
# continues from the newest checkpoint in its run directory instead of starting over. Keep
# `train.checkpoint_every` short enough that a checkpoint exists well before `timeout_min`.
defaults:
  - submitit_slurm

_target_: hydra_plugins.macmarl_launchers.resuming_submitit.ResumingSlurmLauncher

partition: null          # sbatch --partition; null = the cluster's default partition
timeout_min: 240         # sbatch --time, in minutes, per job (one run, or one run segment)
cpus_per_task: 2         # sbatch --cpus-per-task (torch uses train.torch_threads of them, 1 by default)
mem_gb: 8                # sbatch --mem, in GB per node
array_parallelism: 64    # at most this many jobs of the array run at once (sbatch --array=...%N)
max_num_timeout: 5       # requeue a job after this many time-outs at most (preemptions: unlimited)
signal_delay_s: 120      # warning time before the limit, to let the requeue happen
gpus_per_node: null
tasks_per_node: 1
nodes: 1
qos: null
account: null
# Anything else sbatch takes, e.g. {mail-type: FAIL, mail-user: me@lab.org}.
additional_parameters: {}
# Shell lines run in the sbatch script before the job, e.g. ["module load python/3.11", "source .venv/bin/activate"].
setup: null
