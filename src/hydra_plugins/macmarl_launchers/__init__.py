"""macmarl's Hydra launcher plugins (Hydra only loads launchers from the ``hydra_plugins`` package).

``resuming_submitit`` holds the submitit launchers whose requeued jobs pass ``resume=true``;
``conf/hydra/launcher/slurm.yaml`` and ``submitit_local.yaml`` select them.
"""
