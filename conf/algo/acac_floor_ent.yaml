# Beyond the paper (opt-in, issue 26 item 3): the BoxPushing escape variant. acac_eps_floor (epsilon
# held at a floor of 0.6) plus the entropy bonus of acac_softmax_ent (0.3 on the actor's own softmax).
# Why both: every bp10 seed that finds the big box does so while eps lies between ~0.4 and ~0.8, and
# none after eps leaves that window, so the floor keeps the random joint pushes coming; but an actor
# whose softmax has saturated on the small boxes learns almost nothing from them
# (d log pi_eps(a) / d z_a ~ (1 - eps) p(a)), which the softmax entropy prevents.
# Measured (AMD EPYC, 20 seeds, 500K steps): bp6, bp8 and bp10 20/20 each (the default: bp10 6/20).
# For BoxPushing only: on ovcA7 the floor keeps 60 % of the macro-actions random and no evaluation
# passes 200 by 7M steps (the default: 4.7M). docs/algorithms.md, "Escape rates". The faithful `acac`
# stays the default.
defaults:
  - acac_eps_floor
  - _self_
name: acac_floor_ent
entropy_of: softmax
ent_coef: 0.3
