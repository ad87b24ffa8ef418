# ACAC without self-attention: concatenated agent features through an MLP (spec 3.4).
defaults:
  - acac
  - _self_
name: acac_no_sa
use_attention: false
