# Mac-IAICC (spec 6.2): one padded joint critic per agent (MLP+GRU over every joint decision
# point), read out at the agent's own starts; target = the agent's n-step return over its own
# macro-actions. Actors without time embedding / LayerNorm. Learner settings as Mac-NIACC.
defaults:
  - mac_niacc
  - _self_
name: mac_iaicc
critic: padded_per_agent
return_target: nstep_own
advantage_at: start
