# ACAC with micro-level GAE (lambda^tau per segment, spec 4.2).
defaults:
  - acac
  - _self_
name: acac_micro_gae
lambda_mode: micro
