# ACAC with the released code's last-segment critic target (spec quirk 1: the value term at the
# last joint segment left at 0), i.e. `algo=acac algo.faithful_last_target=true` under its own name
# so that a sweep can run it beside the default in one grid (issue 26, benchmarks/results/escape_rates/).
defaults:
  - acac
  - _self_
name: acac_faithful_target
faithful_last_target: true
