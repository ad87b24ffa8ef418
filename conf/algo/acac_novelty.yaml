# Beyond the paper (opt-in, issue 26 item 3): ACAC plus a count-based novelty bonus over the env's
# global state, for training only (macmarl.exploration): each micro-step adds novelty_coef / sqrt(n)
# to the team reward, n counting the run's visits to the state reached. Why: a seed's bp10 outcome is
# set by its early sampled trajectory (the sampling-stream diagnostic in docs/algorithms.md), and the
# event the small-box optimum hides, the big box moving, happens only when both agents push it
# together; the global state changes exactly then, so first moves of the big box pay a bonus that a
# policy settled on the small boxes keeps missing. The faithful `acac` stays the default.
defaults:
  - acac
  - _self_
name: acac_novelty
novelty_coef: 1.0
