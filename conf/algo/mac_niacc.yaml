# Mac-NIACC (spec 6.1): one centralized critic over the padded joint macro-observations (MLP+GRU,
# one step per joint decision point), n-step joint macro return, each macro-action credited with
# the advantage of the joint segment where it ends. Actors without time embedding / LayerNorm.
# c_lr 3e-3 is the ACAC defaults-file value (spec 6.3 recommendation); n_step_td 5 (bp10: 10,
# conf/tuning/).
defaults:
  - _one_epoch
  - _self_
name: mac_niacc
critic: padded_joint
loss: vanilla
return_target: nstep
advantage_at: end
n_step_td: 5
a_lr: 3.0e-4
c_lr: 3.0e-3
use_popart: false
time_emb: false
time_emb_actor: false
use_actor_ln: false
use_attention: false
