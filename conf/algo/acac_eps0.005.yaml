# ACAC clip-ratio sensitivity (spec 4.3, the paper's "eps0.005"; run on the Overcooked 7x7 maps):
# clip_ratio 0.005 on every env (the algo file is applied after the env file's clip ratio).
defaults:
  - acac
  - _self_
name: acac_eps0.005
clip_ratio: 0.005
