# @package _global_
# MAPPO on this micro env: the shared MAPPO rows (tuning/mappo_micro.yaml).
defaults:
  - mappo_micro
