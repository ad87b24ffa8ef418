# Beyond the paper (opt-in, issue 26 item 3): ACAC plus an entropy bonus on the actor's own softmax
# (algo.entropy_of=softmax), not on the eps-mixed behaviour policy. Why: while eps is large (0.7 when
# the released code's bp10 seeds find the big box, ~130K steps) the mixture's entropy barely depends on
# the softmax, so a bonus on it (acac_advnorm_ent: 0/9) cannot stop the softmax from saturating on the
# small boxes, and a saturated softmax gives the rare big-box deliveries in the eps data almost no
# gradient (d log pi_eps(a) / d z_a ~ (1 - eps) p(a)). Raw PPO advantages (no standardisation).
# Measured (AMD EPYC, 20 seeds at 200K): bp10 12/20 against the default's 6/20 (Fisher p = 0.056), the same
# 12/20 at 500K (docs/algorithms.md, "Escape rates"). The faithful `acac` stays the default.
defaults:
  - acac
  - _self_
name: acac_softmax_ent
entropy_of: softmax
ent_coef: 0.3
