"""Adapters to other RL libraries (each an optional extra: ``pip install -e '.[torchrl]'`` ...).

* :mod:`macmarl.integrations.torchrl`: ``MacroReady`` transform and ``make_torchrl_env``.
* :mod:`macmarl.integrations.benchmarl`: a BenchMARL task class over every macmarl env name.

Nothing is imported here, so that a missing optional library fails only where it is used.
"""
