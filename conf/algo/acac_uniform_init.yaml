# Beyond the paper (opt-in, issue 26 item 3): ACAC whose actors start near the uniform policy.
# Why: with the reference's Xavier gain 1.0 on the actor's output layer, the initial policy at the
# reset observation is far from uniform and differs by seed (entropy 0.6-2.0 of log 8 = 2.08 on bp10,
# one action at up to 0.87), and on bp10 the same seeds fail in every variant tried (0, 5, 6, 7, 12
# and 16 in the default, acac_softmax_ent and the fast-epsilon screen), which share only the initial
# weights and the sampling stream. A gain of 0.01 on that layer (the on-policy practice of
# Andrychowicz et al. 2021) makes every seed start uniform; the other layers are drawn unchanged.
# Measured (AMD EPYC, 20 seeds at 200K): bp10 7/20 against the default's 6/20, so no effect
# (docs/algorithms.md, "Escape rates"). The faithful `acac` stays the default.
defaults:
  - acac
  - _self_
name: acac_uniform_init
actor_out_gain: 0.01
