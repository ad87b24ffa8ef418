# ACAC (spec 4): PPO with macro-level GAE, agent-centric critic with attention, PopArt.
# Per-env values (clip, epochs, sizes, eps schedule, target period) come from env/<name>.yaml,
# which is applied before this file: a key set here (or in a file built on it) wins on every env.
name: acac
critic: agent_centric
loss: ppo
return_target: gae
lambda_mode: macro
gae_lambda: 0.95
faithful_last_target: false
use_attention: true
use_popart: true
duplicate: false
time_emb: true
time_emb_actor: true
