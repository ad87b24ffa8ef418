# Beyond the paper (opt-in): ACAC whose PPO surrogate uses advantages standardised over the batch,
# plus an entropy bonus of 0.01. The softmax policy collapses long before the big box is found on
# bp8/bp10 (benchmarks/diagnostics/README.md); standardising gives the 0.01 bonus the same weight
# on every map. The faithful `acac` stays the default. Measured (benchmarks/results/escape/): 0/5 bp8,
# 0/4 bp10 solved: it does NOT escape the two-small-boxes optimum; kept as a recorded negative result.
defaults:
  - acac
  - _self_
name: acac_advnorm_ent
loss: ppo_adv_norm
ent_coef: 0.01
