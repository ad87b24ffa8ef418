# @package _global_
# MPE2 simple_spread (3 agents) with "go to landmark k" / "stay" macro-actions: an env nobody here
# wrote, made a macmarl-contract env by MacroActionWrapper and trained through the adapter.
# Needs `pip install "macmarl[mpe]"`. Use with experiment=custom_env (epsilon over 10% of the run):
#   macmarl-train env=mpe_spread3 experiment=custom_env total_timesteps=30000
defaults:
  - _boxpushing
  - _self_
env:
  name: mpe_spread3
  entry_point: macmarl_envs.wrappers.mpe:spread_macro_env
  max_len: 25
  gamma: 0.99
