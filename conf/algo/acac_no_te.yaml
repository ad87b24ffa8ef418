# ACAC without time embedding (actors and critic see raw observations).
defaults:
  - acac
  - _self_
name: acac_no_te
time_emb: false
time_emb_actor: false
