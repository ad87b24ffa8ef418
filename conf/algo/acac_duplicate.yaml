# ACAC-Duplicate: every agent encoder steps at every joint decision point (spec 3.3).
defaults:
  - acac
  - _self_
name: acac_duplicate
duplicate: true
