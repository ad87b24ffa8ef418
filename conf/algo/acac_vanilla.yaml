# ACAC-Vanilla (spec 5): ACAC's actors and agent-centric critic, the baselines' loss: one epoch,
# n-step macro return from the target critic, advantage from the updated critic at each
# macro-action's start, gamma^t_end-weighted policy gradient; no PPO/GAE/PopArt.
defaults:
  - acac
  - _one_epoch
  - _self_
name: acac_vanilla
loss: vanilla
return_target: nstep
advantage_at: start
use_popart: false
faithful_bootstrap_time: false  # true: the reference's shifted bootstrap time indices (quirk 11)
