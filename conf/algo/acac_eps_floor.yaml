# Beyond the paper (opt-in, issue 26 item 3): ACAC whose epsilon stops at a floor of 0.6, reached after
# 2,500 counted episodes (~40K steps on bp10), instead of falling to 0.01 over 30,000 episodes. Why: on
# bp10 every seed that finds the big box does so while eps lies between ~0.4 and ~0.8 (default,
# acac_softmax_ent and the fast-epsilon screens alike) and none after eps falls below that, so the
# default's 6/20 is the chance of escaping during one pass through that window. The floor keeps the
# window open: the random joint pushes it needs stay frequent, while the actor's own 40 % of the
# actions carries what it has learned. Evaluation acts at eps = 0 as always. The faithful `acac` stays
# the default (docs/algorithms.md, "Escape rates").
defaults:
  - acac
  - _self_
name: acac_eps_floor
eps_end: 0.6
eps_stable_at: 2500
