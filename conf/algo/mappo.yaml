# MAPPO on the micro-action envs (spec 8, "standard MAPPO"; every hyperparameter an assumption,
# see docs/algorithms.md): per-agent recurrent actors (no time embedding, no LayerNorm), one
# centralized recurrent critic over the joint observation at every step with a PopArt head,
# PPO clip 0.2 on standardised advantages, GAE lambda 0.95, lr 5e-4, 5 epochs, no epsilon
# exploration, entropy bonus 0.01, value bootstraps from the current critic: the target critic is
# synced every iteration. These replace the ACAC values of env/<name>.yaml (applied before this file).
name: mappo
critic: padded_joint
loss: ppo_adv_norm
return_target: gae
lambda_mode: micro
gae_lambda: 0.95
a_lr: 5.0e-4
c_lr: 5.0e-4
use_popart: true
time_emb: false
time_emb_actor: false
use_actor_ln: false
use_attention: false
ent_coef: 0.01
clip_ratio: 0.2
n_epochs: 5
eps_start: 0.0
eps_end: 0.0
c_target_update_freq: ${train.train_freq}
