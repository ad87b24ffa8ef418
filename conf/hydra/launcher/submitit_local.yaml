# The submitit launcher with its local executor: the Slurm code path (pickled jobs, signal
# handling, requeue with `resume=true`) run as local processes, for tests and dry runs.
#
#   macmarl-train --multirun hydra/launcher=submitit_local env=bp6 algo=acac seed=0,1 total_timesteps=...
#
# This file has the plugin's own name, so it cannot list the plugin's `submitit_local` schema
# in its defaults (that would name itself); it spells out the plugin's fields instead. Hydra
# 1.3 still validates it against that schema (good: typos fail) but prints a deprecation
# UserWarning about "automatic schema matching" each run; that warning is harmless.
# All jobs of the sweep start at once (the local executor has no array parallelism limit).
_target_: hydra_plugins.macmarl_launchers.resuming_submitit.ResumingLocalLauncher
submitit_folder: ${hydra.sweep.dir}/.submitit/%j
name: ${hydra.job.name}
timeout_min: 60          # per job; the job is signalled 30 s before and requeued with resume=true
cpus_per_task: 1
gpus_per_node: 0
tasks_per_node: 1
mem_gb: null
nodes: 1
stderr_to_stdout: false
