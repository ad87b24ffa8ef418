"""macmarl: asynchronous multi-agent RL with macro-actions (ACAC and its baselines).

Entry points: ``macmarl-train`` / ``python -m macmarl.train`` (the Hydra app) and
:func:`macmarl.trainer.run_training` for a programmatic run.
"""

__version__ = "0.1.0"
