# ACAC clip-ratio sensitivity (spec 4.3, the paper's "eps0.015"): clip_ratio 0.015. The env files set
# clip_ratio after the algo file, so the value is applied by conf/tuning/acac_eps0.015_<env>.yaml
# (Overcooked 7x7 maps, where the paper ran it); other envs keep their clip ratio.
defaults:
  - acac
  - _self_
name: acac_eps0.015
clip_ratio: 0.015
