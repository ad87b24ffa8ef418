# Resolved config sections of `macmarl-train algo=acac env=<env>` (experiment=default) for every
# env, as composed before the env files shared their rows (conf/env/_*.yaml): the paper's per-env
# ACAC values. tests/test_config_compose.py checks that every value here still reaches plain acac.
bp10:
  total_timesteps: 500000
  env:
    name: bp10
    max_len: 100
    gamma: 0.98
    kwargs: {}
  algo:
    name: acac
    critic: agent_centric
    loss: ppo
    return_target: gae
    gae_lambda: 0.95
    lambda_mode: macro
    faithful_last_target: false
    n_step_td: 5
    advantage_at: start
    faithful_bootstrap_time: false
    clip_ratio: 0.05
    n_epochs: 2
    n_minibatch: 1
    a_lr: 0.0003
    c_lr: 0.0003
    grad_clip_norm: 0.0
    ent_coef: 0.0
    c_target_update_freq: 64
    eps_start: 1.0
    eps_end: 0.01
    eps_stable_at: 30000
    actor_mlp:
    - 32
    - 32
    actor_rnn: 32
    critic_mlp:
    - 32
    - 32
    critic_rnn: 32
    time_emb: true
    time_emb_actor: true
    time_emb_dim: 2
    use_actor_ln: true
    use_attention: true
    n_heads: 2
    attn_dropout: 0.1
    attn_positions: 1024
    critic_dropout_always: true
    value_head: mean_linear
    use_popart: true
    popart_beta: 0.99999
    duplicate: false
  train:
    n_env: 32
    train_freq: 16
    collection: faithful
    eval_freq: 96
    eval_num_epi: 10
    checkpoint_every: 100
    torch_threads: 1
    deterministic: false
    max_iterations: 0
bp10_micro:
  total_timesteps: 500000
  env:
    name: bp10_micro
    max_len: 100
    gamma: 0.98
    kwargs: {}
  algo:
    name: acac
    critic: agent_centric
    loss: ppo
    return_target: gae
    gae_lambda: 0.95
    lambda_mode: macro
    faithful_last_target: false
    n_step_td: 5
    advantage_at: start
    faithful_bootstrap_time: false
    clip_ratio: 0.05
    n_epochs: 2
    n_minibatch: 1
    a_lr: 0.0003
    c_lr: 0.0003
    grad_clip_norm: 0.0
    ent_coef: 0.0
    c_target_update_freq: 128
    eps_start: 1.0
    eps_end: 0.01
    eps_stable_at: 30000
    actor_mlp:
    - 32
    - 32
    actor_rnn: 32
    critic_mlp:
    - 32
    - 32
    critic_rnn: 32
    time_emb: true
    time_emb_actor: true
    time_emb_dim: 2
    use_actor_ln: true
    use_attention: true
    n_heads: 2
    attn_dropout: 0.1
    attn_positions: 1024
    critic_dropout_always: true
    value_head: mean_linear
    use_popart: true
    popart_beta: 0.99999
    duplicate: false
  train:
    n_env: 32
    train_freq: 32
    collection: faithful
    eval_freq: 96
    eval_num_epi: 10
    checkpoint_every: 100
    torch_threads: 1
    deterministic: false
    max_iterations: 0
bp6:
  total_timesteps: 500000
  env:
    name: bp6
    max_len: 100
    gamma: 0.98
    kwargs: {}
  algo:
    name: acac
    critic: agent_centric
    loss: ppo
    return_target: gae
    gae_lambda: 0.95
    lambda_mode: macro
    faithful_last_target: false
    n_step_td: 5
    advantage_at: start
    faithful_bootstrap_time: false
    clip_ratio: 0.05
    n_epochs: 2
    n_minibatch: 1
    a_lr: 0.0003
    c_lr: 0.0003
    grad_clip_norm: 0.0
    ent_coef: 0.0
    c_target_update_freq: 64
    eps_start: 1.0
    eps_end: 0.01
    eps_stable_at: 30000
    actor_mlp:
    - 32
    - 32
    actor_rnn: 32
    critic_mlp:
    - 32
    - 32
    critic_rnn: 32
    time_emb: true
    time_emb_actor: true
    time_emb_dim: 2
    use_actor_ln: true
    use_attention: true
    n_heads: 2
    attn_dropout: 0.1
    attn_positions: 1024
    critic_dropout_always: true
    value_head: mean_linear
    use_popart: true
    popart_beta: 0.99999
    duplicate: false
  train:
    n_env: 32
    train_freq: 16
    collection: faithful
    eval_freq: 96
    eval_num_epi: 10
    checkpoint_every: 100
    torch_threads: 1
    deterministic: false
    max_iterations: 0
bp6_micro:
  total_timesteps: 500000
  env:
    name: bp6_micro
    max_len: 100
    gamma: 0.98
    kwargs: {}
  algo:
    name: acac
    critic: agent_centric
    loss: ppo
    return_target: gae
    gae_lambda: 0.95
    lambda_mode: macro
    faithful_last_target: false
    n_step_td: 5
    advantage_at: start
    faithful_bootstrap_time: false
    clip_ratio: 0.05
    n_epochs: 2
    n_minibatch: 1
    a_lr: 0.0003
    c_lr: 0.0003
    grad_clip_norm: 0.0
    ent_coef: 0.0
    c_target_update_freq: 64
    eps_start: 1.0
    eps_end: 0.01
    eps_stable_at: 30000
    actor_mlp:
    - 32
    - 32
    actor_rnn: 32
    critic_mlp:
    - 32
    - 32
    critic_rnn: 32
    time_emb: true
    time_emb_actor: true
    time_emb_dim: 2
    use_actor_ln: true
    use_attention: true
    n_heads: 2
    attn_dropout: 0.1
    attn_positions: 1024
    critic_dropout_always: true
    value_head: mean_linear
    use_popart: true
    popart_beta: 0.99999
    duplicate: false
  train:
    n_env: 32
    train_freq: 16
    collection: faithful
    eval_freq: 96
    eval_num_epi: 10
    checkpoint_every: 100
    torch_threads: 1
    deterministic: false
    max_iterations: 0
bp8:
  total_timesteps: 500000
  env:
    name: bp8
    max_len: 100
    gamma: 0.98
    kwargs: {}
  algo:
    name: acac
    critic: agent_centric
    loss: ppo
    return_target: gae
    gae_lambda: 0.95
    lambda_mode: macro
    faithful_last_target: false
    n_step_td: 5
    advantage_at: start
    faithful_bootstrap_time: false
    clip_ratio: 0.05
    n_epochs: 2
    n_minibatch: 1
    a_lr: 0.0003
    c_lr: 0.0003
    grad_clip_norm: 0.0
    ent_coef: 0.0
    c_target_update_freq: 64
    eps_start: 1.0
    eps_end: 0.01
    eps_stable_at: 30000
    actor_mlp:
    - 32
    - 32
    actor_rnn: 32
    critic_mlp:
    - 32
    - 32
    critic_rnn: 32
    time_emb: true
    time_emb_actor: true
    time_emb_dim: 2
    use_actor_ln: true
    use_attention: true
    n_heads: 2
    attn_dropout: 0.1
    attn_positions: 1024
    critic_dropout_always: true
    value_head: mean_linear
    use_popart: true
    popart_beta: 0.99999
    duplicate: false
  train:
    n_env: 32
    train_freq: 16
    collection: faithful
    eval_freq: 96
    eval_num_epi: 10
    checkpoint_every: 100
    torch_threads: 1
    deterministic: false
    max_iterations: 0
bp8_micro:
  total_timesteps: 500000
  env:
    name: bp8_micro
    max_len: 100
    gamma: 0.98
    kwargs: {}
  algo:
    name: acac
    critic: agent_centric
    loss: ppo
    return_target: gae
    gae_lambda: 0.95
    lambda_mode: macro
    faithful_last_target: false
    n_step_td: 5
    advantage_at: start
    faithful_bootstrap_time: false
    clip_ratio: 0.05
    n_epochs: 2
    n_minibatch: 1
    a_lr: 0.0003
    c_lr: 0.0003
    grad_clip_norm: 0.0
    ent_coef: 0.0
    c_target_update_freq: 128
    eps_start: 1.0
    eps_end: 0.01
    eps_stable_at: 30000
    actor_mlp:
    - 32
    - 32
    actor_rnn: 32
    critic_mlp:
    - 32
    - 32
    critic_rnn: 32
    time_emb: true
    time_emb_actor: true
    time_emb_dim: 2
    use_actor_ln: true
    use_attention: true
    n_heads: 2
    attn_dropout: 0.1
    attn_positions: 1024
    critic_dropout_always: true
    value_head: mean_linear
    use_popart: true
    popart_beta: 0.99999
    duplicate: false
  train:
    n_env: 32
    train_freq: 32
    collection: faithful
    eval_freq: 96
    eval_num_epi: 10
    checkpoint_every: 100
    torch_threads: 1
    deterministic: false
    max_iterations: 0
ovcA11_N6:
  total_timesteps: 200000000
  env:
    name: ovcA11_N6
    max_len: 400
    gamma: 0.995
    kwargs: {}
  algo:
    name: acac
    critic: agent_centric
    loss: ppo
    return_target: gae
    gae_lambda: 0.95
    lambda_mode: macro
    faithful_last_target: false
    n_step_td: 5
    advantage_at: start
    faithful_bootstrap_time: false
    clip_ratio: 0.01
    n_epochs: 5
    n_minibatch: 1
    a_lr: 0.0003
    c_lr: 0.0003
    grad_clip_norm: 0.0
    ent_coef: 0.0
    c_target_update_freq: 32
    eps_start: 1.0
    eps_end: 0.05
    eps_stable_at: 20000
    actor_mlp:
    - 128
    - 64
    actor_rnn: 64
    critic_mlp:
    - 128
    - 64
    critic_rnn: 64
    time_emb: true
    time_emb_actor: true
    time_emb_dim: 2
    use_actor_ln: true
    use_attention: true
    n_heads: 2
    attn_dropout: 0.1
    attn_positions: 1024
    critic_dropout_always: true
    value_head: mean_linear
    use_popart: true
    popart_beta: 0.99999
    duplicate: false
  train:
    n_env: 8
    train_freq: 8
    collection: faithful
    eval_freq: 200
    eval_num_epi: 20
    checkpoint_every: 100
    torch_threads: 1
    deterministic: false
    max_iterations: 0
ovcA7:
  total_timesteps: 20000000
  env:
    name: ovcA7
    max_len: 200
    gamma: 0.99
    kwargs: {}
  algo:
    name: acac
    critic: agent_centric
    loss: ppo
    return_target: gae
    gae_lambda: 0.95
    lambda_mode: macro
    faithful_last_target: false
    n_step_td: 5
    advantage_at: start
    faithful_bootstrap_time: false
    clip_ratio: 0.01
    n_epochs: 5
    n_minibatch: 1
    a_lr: 0.0003
    c_lr: 0.0003
    grad_clip_norm: 0.0
    ent_coef: 0.0
    c_target_update_freq: 32
    eps_start: 1.0
    eps_end: 0.05
    eps_stable_at: 20000
    actor_mlp:
    - 32
    - 32
    actor_rnn: 32
    critic_mlp:
    - 128
    - 64
    critic_rnn: 64
    time_emb: true
    time_emb_actor: true
    time_emb_dim: 2
    use_actor_ln: true
    use_attention: true
    n_heads: 2
    attn_dropout: 0.1
    attn_positions: 1024
    critic_dropout_always: true
    value_head: mean_linear
    use_popart: true
    popart_beta: 0.99999
    duplicate: false
  train:
    n_env: 8
    train_freq: 8
    collection: faithful
    eval_freq: 200
    eval_num_epi: 20
    checkpoint_every: 100
    torch_threads: 1
    deterministic: false
    max_iterations: 0
ovcA7_micro:
  total_timesteps: 20000000
  env:
    name: ovcA7_micro
    max_len: 200
    gamma: 0.99
    kwargs: {}
  algo:
    name: acac
    critic: agent_centric
    loss: ppo
    return_target: gae
    gae_lambda: 0.95
    lambda_mode: macro
    faithful_last_target: false
    n_step_td: 5
    advantage_at: start
    faithful_bootstrap_time: false
    clip_ratio: 0.01
    n_epochs: 5
    n_minibatch: 1
    a_lr: 0.0003
    c_lr: 0.0003
    grad_clip_norm: 0.0
    ent_coef: 0.0
    c_target_update_freq: 8
    eps_start: 1.0
    eps_end: 0.05
    eps_stable_at: 20000
    actor_mlp:
    - 128
    - 64
    actor_rnn: 64
    critic_mlp:
    - 128
    - 64
    critic_rnn: 64
    time_emb: true
    time_emb_actor: true
    time_emb_dim: 2
    use_actor_ln: true
    use_attention: true
    n_heads: 2
    attn_dropout: 0.1
    attn_positions: 1024
    critic_dropout_always: true
    value_head: mean_linear
    use_popart: true
    popart_beta: 0.99999
    duplicate: false
  train:
    n_env: 8
    train_freq: 8
    collection: faithful
    eval_freq: 200
    eval_num_epi: 20
    checkpoint_every: 100
    torch_threads: 1
    deterministic: false
    max_iterations: 0
ovcAR11_N6:
  total_timesteps: 200000000
  env:
    name: ovcAR11_N6
    max_len: 400
    gamma: 0.995
    kwargs: {}
  algo:
    name: acac
    critic: agent_centric
    loss: ppo
    return_target: gae
    gae_lambda: 0.95
    lambda_mode: macro
    faithful_last_target: false
    n_step_td: 5
    advantage_at: start
    faithful_bootstrap_time: false
    clip_ratio: 0.01
    n_epochs: 5
    n_minibatch: 1
    a_lr: 0.0003
    c_lr: 0.0003
    grad_clip_norm: 0.0
    ent_coef: 0.0
    c_target_update_freq: 32
    eps_start: 1.0
    eps_end: 0.05
    eps_stable_at: 20000
    actor_mlp:
    - 128
    - 64
    actor_rnn: 64
    critic_mlp:
    - 128
    - 64
    critic_rnn: 64
    time_emb: true
    time_emb_actor: true
    time_emb_dim: 2
    use_actor_ln: true
    use_attention: true
    n_heads: 2
    attn_dropout: 0.1
    attn_positions: 1024
    critic_dropout_always: true
    value_head: mean_linear
    use_popart: true
    popart_beta: 0.99999
    duplicate: false
  train:
    n_env: 8
    train_freq: 8
    collection: faithful
    eval_freq: 200
    eval_num_epi: 20
    checkpoint_every: 100
    torch_threads: 1
    deterministic: false
    max_iterations: 0
ovcAR7:
  total_timesteps: 40000000
  env:
    name: ovcAR7
    max_len: 200
    gamma: 0.99
    kwargs: {}
  algo:
    name: acac
    critic: agent_centric
    loss: ppo
    return_target: gae
    gae_lambda: 0.95
    lambda_mode: macro
    faithful_last_target: false
    n_step_td: 5
    advantage_at: start
    faithful_bootstrap_time: false
    clip_ratio: 0.01
    n_epochs: 5
    n_minibatch: 1
    a_lr: 0.0003
    c_lr: 0.0003
    grad_clip_norm: 0.0
    ent_coef: 0.0
    c_target_update_freq: 32
    eps_start: 1.0
    eps_end: 0.05
    eps_stable_at: 20000
    actor_mlp:
    - 32
    - 32
    actor_rnn: 32
    critic_mlp:
    - 128
    - 64
    critic_rnn: 64
    time_emb: true
    time_emb_actor: true
    time_emb_dim: 2
    use_actor_ln: true
    use_attention: true
    n_heads: 2
    attn_dropout: 0.1
    attn_positions: 1024
    critic_dropout_always: true
    value_head: mean_linear
    use_popart: true
    popart_beta: 0.99999
    duplicate: false
  train:
    n_env: 8
    train_freq: 8
    collection: faithful
    eval_freq: 200
    eval_num_epi: 20
    checkpoint_every: 100
    torch_threads: 1
    deterministic: false
    max_iterations: 0
ovcAR7_micro:
  total_timesteps: 40000000
  env:
    name: ovcAR7_micro
    max_len: 200
    gamma: 0.99
    kwargs: {}
  algo:
    name: acac
    critic: agent_centric
    loss: ppo
    return_target: gae
    gae_lambda: 0.95
    lambda_mode: macro
    faithful_last_target: false
    n_step_td: 5
    advantage_at: start
    faithful_bootstrap_time: false
    clip_ratio: 0.01
    n_epochs: 5
    n_minibatch: 1
    a_lr: 0.0003
    c_lr: 0.0003
    grad_clip_norm: 0.0
    ent_coef: 0.0
    c_target_update_freq: 32
    eps_start: 1.0
    eps_end: 0.05
    eps_stable_at: 20000
    actor_mlp:
    - 128
    - 64
    actor_rnn: 64
    critic_mlp:
    - 128
    - 64
    critic_rnn: 64
    time_emb: true
    time_emb_actor: true
    time_emb_dim: 2
    use_actor_ln: true
    use_attention: true
    n_heads: 2
    attn_dropout: 0.1
    attn_positions: 1024
    critic_dropout_always: true
    value_head: mean_linear
    use_popart: true
    popart_beta: 0.99999
    duplicate: false
  train:
    n_env: 8
    train_freq: 8
    collection: faithful
    eval_freq: 200
    eval_num_epi: 20
    checkpoint_every: 100
    torch_threads: 1
    deterministic: false
    max_iterations: 0
ovcB11_N6:
  total_timesteps: 200000000
  env:
    name: ovcB11_N6
    max_len: 400
    gamma: 0.995
    kwargs: {}
  algo:
    name: acac
    critic: agent_centric
    loss: ppo
    return_target: gae
    gae_lambda: 0.95
    lambda_mode: macro
    faithful_last_target: false
    n_step_td: 5
    advantage_at: start
    faithful_bootstrap_time: false
    clip_ratio: 0.01
    n_epochs: 5
    n_minibatch: 1
    a_lr: 0.0003
    c_lr: 0.0003
    grad_clip_norm: 0.0
    ent_coef: 0.0
    c_target_update_freq: 32
    eps_start: 1.0
    eps_end: 0.05
    eps_stable_at: 20000
    actor_mlp:
    - 128
    - 64
    actor_rnn: 64
    critic_mlp:
    - 128
    - 64
    critic_rnn: 64
    time_emb: true
    time_emb_actor: true
    time_emb_dim: 2
    use_actor_ln: true
    use_attention: true
    n_heads: 2
    attn_dropout: 0.1
    attn_positions: 1024
    critic_dropout_always: true
    value_head: mean_linear
    use_popart: true
    popart_beta: 0.99999
    duplicate: false
  train:
    n_env: 8
    train_freq: 8
    collection: faithful
    eval_freq: 200
    eval_num_epi: 20
    checkpoint_every: 100
    torch_threads: 1
    deterministic: false
    max_iterations: 0
ovcB7:
  total_timesteps: 20000000
  env:
    name: ovcB7
    max_len: 200
    gamma: 0.99
    kwargs: {}
  algo:
    name: acac
    critic: agent_centric
    loss: ppo
    return_target: gae
    gae_lambda: 0.95
    lambda_mode: macro
    faithful_last_target: false
    n_step_td: 5
    advantage_at: start
    faithful_bootstrap_time: false
    clip_ratio: 0.01
    n_epochs: 5
    n_minibatch: 1
    a_lr: 0.0003
    c_lr: 0.0003
    grad_clip_norm: 0.0
    ent_coef: 0.0
    c_target_update_freq: 32
    eps_start: 1.0
    eps_end: 0.05
    eps_stable_at: 20000
    actor_mlp:
    - 32
    - 32
    actor_rnn: 32
    critic_mlp:
    - 128
    - 64
    critic_rnn: 64
    time_emb: true
    time_emb_actor: true
    time_emb_dim: 2
    use_actor_ln: true
    use_attention: true
    n_heads: 2
    attn_dropout: 0.1
    attn_positions: 1024
    critic_dropout_always: true
    value_head: mean_linear
    use_popart: true
    popart_beta: 0.99999
    duplicate: false
  train:
    n_env: 8
    train_freq: 8
    collection: faithful
    eval_freq: 200
    eval_num_epi: 20
    checkpoint_every: 100
    torch_threads: 1
    deterministic: false
    max_iterations: 0
ovcB7_micro:
  total_timesteps: 20000000
  env:
    name: ovcB7_micro
    max_len: 200
    gamma: 0.99
    kwargs: {}
  algo:
    name: acac
    critic: agent_centric
    loss: ppo
    return_target: gae
    gae_lambda: 0.95
    lambda_mode: macro
    faithful_last_target: false
    n_step_td: 5
    advantage_at: start
    faithful_bootstrap_time: false
    clip_ratio: 0.01
    n_epochs: 5
    n_minibatch: 1
    a_lr: 0.0003
    c_lr: 0.0003
    grad_clip_norm: 0.0
    ent_coef: 0.0
    c_target_update_freq: 16
    eps_start: 1.0
    eps_end: 0.05
    eps_stable_at: 20000
    actor_mlp:
    - 128
    - 64
    actor_rnn: 64
    critic_mlp:
    - 128
    - 64
    critic_rnn: 64
    time_emb: true
    time_emb_actor: true
    time_emb_dim: 2
    use_actor_ln: true
    use_attention: true
    n_heads: 2
    attn_dropout: 0.1
    attn_positions: 1024
    critic_dropout_always: true
    value_head: mean_linear
    use_popart: true
    popart_beta: 0.99999
    duplicate: false
  train:
    n_env: 8
    train_freq: 4
    collection: faithful
    eval_freq: 200
    eval_num_epi: 20
    checkpoint_every: 100
    torch_threads: 1
    deterministic: false
    max_iterations: 0
ovcBR11_N6:
  total_timesteps: 200000000
  env:
    name: ovcBR11_N6
    max_len: 400
    gamma: 0.995
    kwargs: {}
  algo:
    name: acac
    critic: agent_centric
    loss: ppo
    return_target: gae
    gae_lambda: 0.95
    lambda_mode: macro
    faithful_last_target: false
    n_step_td: 5
    advantage_at: start
    faithful_bootstrap_time: false
    clip_ratio: 0.01
    n_epochs: 5
    n_minibatch: 1
    a_lr: 0.0003
    c_lr: 0.0003
    grad_clip_norm: 0.0
    ent_coef: 0.0
    c_target_update_freq: 32
    eps_start: 1.0
    eps_end: 0.05
    eps_stable_at: 20000
    actor_mlp:
    - 128
    - 64
    actor_rnn: 64
    critic_mlp:
    - 128
    - 64
    critic_rnn: 64
    time_emb: true
    time_emb_actor: true
    time_emb_dim: 2
    use_actor_ln: true
    use_attention: true
    n_heads: 2
    attn_dropout: 0.1
    attn_positions: 1024
    critic_dropout_always: true
    value_head: mean_linear
    use_popart: true
    popart_beta: 0.99999
    duplicate: false
  train:
    n_env: 8
    train_freq: 8
    collection: faithful
    eval_freq: 200
    eval_num_epi: 20
    checkpoint_every: 100
    torch_threads: 1
    deterministic: false
    max_iterations: 0
ovcBR7:
  total_timesteps: 40000000
  env:
    name: ovcBR7
    max_len: 200
    gamma: 0.99
    kwargs: {}
  algo:
    name: acac
    critic: agent_centric
    loss: ppo
    return_target: gae
    gae_lambda: 0.95
    lambda_mode: macro
    faithful_last_target: false
    n_step_td: 5
    advantage_at: start
    faithful_bootstrap_time: false
    clip_ratio: 0.01
    n_epochs: 5
    n_minibatch: 1
    a_lr: 0.0003
    c_lr: 0.0003
    grad_clip_norm: 0.0
    ent_coef: 0.0
    c_target_update_freq: 32
    eps_start: 1.0
    eps_end: 0.05
    eps_stable_at: 20000
    actor_mlp:
    - 32
    - 32
    actor_rnn: 32
    critic_mlp:
    - 128
    - 64
    critic_rnn: 64
    time_emb: true
    time_emb_actor: true
    time_emb_dim: 2
    use_actor_ln: true
    use_attention: true
    n_heads: 2
    attn_dropout: 0.1
    attn_positions: 1024
    critic_dropout_always: true
    value_head: mean_linear
    use_popart: true
    popart_beta: 0.99999
    duplicate: false
  train:
    n_env: 8
    train_freq: 8
    collection: faithful
    eval_freq: 200
    eval_num_epi: 20
    checkpoint_every: 100
    torch_threads: 1
    deterministic: false
    max_iterations: 0
ovcBR7_micro:
  total_timesteps: 40000000
  env:
    name: ovcBR7_micro
    max_len: 200
    gamma: 0.99
    kwargs: {}
  algo:
    name: acac
    critic: agent_centric
    loss: ppo
    return_target: gae
    gae_lambda: 0.95
    lambda_mode: macro
    faithful_last_target: false
    n_step_td: 5
    advantage_at: start
    faithful_bootstrap_time: false
    clip_ratio: 0.01
    n_epochs: 5
    n_minibatch: 1
    a_lr: 0.0003
    c_lr: 0.0003
    grad_clip_norm: 0.0
    ent_coef: 0.0
    c_target_update_freq: 32
    eps_start: 1.0
    eps_end: 0.05
    eps_stable_at: 20000
    actor_mlp:
    - 128
    - 64
    actor_rnn: 64
    critic_mlp:
    - 128
    - 64
    critic_rnn: 64
    time_emb: true
    time_emb_actor: true
    time_emb_dim: 2
    use_actor_ln: true
    use_attention: true
    n_heads: 2
    attn_dropout: 0.1
    attn_positions: 1024
    critic_dropout_always: true
    value_head: mean_linear
    use_popart: true
    popart_beta: 0.99999
    duplicate: false
  train:
    n_env: 8
    train_freq: 4
    collection: faithful
    eval_freq: 200
    eval_num_epi: 20
    checkpoint_every: 100
    torch_threads: 1
    deterministic: false
    max_iterations: 0
ovcC11_N6:
  total_timesteps: 200000000
  env:
    name: ovcC11_N6
    max_len: 400
    gamma: 0.995
    kwargs: {}
  algo:
    name: acac
    critic: agent_centric
    loss: ppo
    return_target: gae
    gae_lambda: 0.95
    lambda_mode: macro
    faithful_last_target: false
    n_step_td: 5
    advantage_at: start
    faithful_bootstrap_time: false
    clip_ratio: 0.01
    n_epochs: 5
    n_minibatch: 1
    a_lr: 0.0003
    c_lr: 0.0003
    grad_clip_norm: 0.0
    ent_coef: 0.0
    c_target_update_freq: 32
    eps_start: 1.0
    eps_end: 0.05
    eps_stable_at: 20000
    actor_mlp:
    - 128
    - 64
    actor_rnn: 64
    critic_mlp:
    - 128
    - 64
    critic_rnn: 64
    time_emb: true
    time_emb_actor: true
    time_emb_dim: 2
    use_actor_ln: true
    use_attention: true
    n_heads: 2
    attn_dropout: 0.1
    attn_positions: 1024
    critic_dropout_always: true
    value_head: mean_linear
    use_popart: true
    popart_beta: 0.99999
    duplicate: false
  train:
    n_env: 8
    train_freq: 8
    collection: faithful
    eval_freq: 200
    eval_num_epi: 20
    checkpoint_every: 100
    torch_threads: 1
    deterministic: false
    max_iterations: 0
ovcC7:
  total_timesteps: 20000000
  env:
    name: ovcC7
    max_len: 200
    gamma: 0.99
    kwargs: {}
  algo:
    name: acac
    critic: agent_centric
    loss: ppo
    return_target: gae
    gae_lambda: 0.95
    lambda_mode: macro
    faithful_last_target: false
    n_step_td: 5
    advantage_at: start
    faithful_bootstrap_time: false
    clip_ratio: 0.01
    n_epochs: 5
    n_minibatch: 1
    a_lr: 0.0003
    c_lr: 0.0003
    grad_clip_norm: 0.0
    ent_coef: 0.0
    c_target_update_freq: 32
    eps_start: 1.0
    eps_end: 0.05
    eps_stable_at: 20000
    actor_mlp:
    - 32
    - 32
    actor_rnn: 32
    critic_mlp:
    - 128
    - 64
    critic_rnn: 64
    time_emb: true
    time_emb_actor: true
    time_emb_dim: 2
    use_actor_ln: true
    use_attention: true
    n_heads: 2
    attn_dropout: 0.1
    attn_positions: 1024
    critic_dropout_always: true
    value_head: mean_linear
    use_popart: true
    popart_beta: 0.99999
    duplicate: false
  train:
    n_env: 8
    train_freq: 8
    collection: faithful
    eval_freq: 200
    eval_num_epi: 20
    checkpoint_every: 100
    torch_threads: 1
    deterministic: false
    max_iterations: 0
ovcC7_micro:
  total_timesteps: 20000000
  env:
    name: ovcC7_micro
    max_len: 200
    gamma: 0.99
    kwargs: {}
  algo:
    name: acac
    critic: agent_centric
    loss: ppo
    return_target: gae
    gae_lambda: 0.95
    lambda_mode: macro
    faithful_last_target: false
    n_step_td: 5
    advantage_at: start
    faithful_bootstrap_time: false
    clip_ratio: 0.01
    n_epochs: 5
    n_minibatch: 1
    a_lr: 0.0003
    c_lr: 0.0003
    grad_clip_norm: 0.0
    ent_coef: 0.0
    c_target_update_freq: 16
    eps_start: 1.0
    eps_end: 0.05
    eps_stable_at: 20000
    actor_mlp:
    - 128
    - 64
    actor_rnn: 64
    critic_mlp:
    - 128
    - 64
    critic_rnn: 64
    time_emb: true
    time_emb_actor: true
    time_emb_dim: 2
    use_actor_ln: true
    use_attention: true
    n_heads: 2
    attn_dropout: 0.1
    attn_positions: 1024
    critic_dropout_always: true
    value_head: mean_linear
    use_popart: true
    popart_beta: 0.99999
    duplicate: false
  train:
    n_env: 8
    train_freq: 8
    collection: faithful
    eval_freq: 200
    eval_num_epi: 20
    checkpoint_every: 100
    torch_threads: 1
    deterministic: false
    max_iterations: 0
ovcCR11_N6:
  total_timesteps: 200000000
  env:
    name: ovcCR11_N6
    max_len: 400
    gamma: 0.995
    kwargs: {}
  algo:
    name: acac
    critic: agent_centric
    loss: ppo
    return_target: gae
    gae_lambda: 0.95
    lambda_mode: macro
    faithful_last_target: false
    n_step_td: 5
    advantage_at: start
    faithful_bootstrap_time: false
    clip_ratio: 0.01
    n_epochs: 5
    n_minibatch: 1
    a_lr: 0.0003
    c_lr: 0.0003
    grad_clip_norm: 0.0
    ent_coef: 0.0
    c_target_update_freq: 32
    eps_start: 1.0
    eps_end: 0.05
    eps_stable_at: 20000
    actor_mlp:
    - 128
    - 64
    actor_rnn: 64
    critic_mlp:
    - 128
    - 64
    critic_rnn: 64
    time_emb: true
    time_emb_actor: true
    time_emb_dim: 2
    use_actor_ln: true
    use_attention: true
    n_heads: 2
    attn_dropout: 0.1
    attn_positions: 1024
    critic_dropout_always: true
    value_head: mean_linear
    use_popart: true
    popart_beta: 0.99999
    duplicate: false
  train:
    n_env: 8
    train_freq: 8
    collection: faithful
    eval_freq: 200
    eval_num_epi: 20
    checkpoint_every: 100
    torch_threads: 1
    deterministic: false
    max_iterations: 0
ovcCR7:
  total_timesteps: 40000000
  env:
    name: ovcCR7
    max_len: 200
    gamma: 0.99
    kwargs: {}
  algo:
    name: acac
    critic: agent_centric
    loss: ppo
    return_target: gae
    gae_lambda: 0.95
    lambda_mode: macro
    faithful_last_target: false
    n_step_td: 5
    advantage_at: start
    faithful_bootstrap_time: false
    clip_ratio: 0.01
    n_epochs: 5
    n_minibatch: 1
    a_lr: 0.0003
    c_lr: 0.0003
    grad_clip_norm: 0.0
    ent_coef: 0.0
    c_target_update_freq: 32
    eps_start: 1.0
    eps_end: 0.05
    eps_stable_at: 20000
    actor_mlp:
    - 32
    - 32
    actor_rnn: 32
    critic_mlp:
    - 128
    - 64
    critic_rnn: 64
    time_emb: true
    time_emb_actor: true
    time_emb_dim: 2
    use_actor_ln: true
    use_attention: true
    n_heads: 2
    attn_dropout: 0.1
    attn_positions: 1024
    critic_dropout_always: true
    value_head: mean_linear
    use_popart: true
    popart_beta: 0.99999
    duplicate: false
  train:
    n_env: 8
    train_freq: 8
    collection: faithful
    eval_freq: 200
    eval_num_epi: 20
    checkpoint_every: 100
    torch_threads: 1
    deterministic: false
    max_iterations: 0
ovcCR7_micro:
  total_timesteps: 40000000
  env:
    name: ovcCR7_micro
    max_len: 200
    gamma: 0.99
    kwargs: {}
  algo:
    name: acac
    critic: agent_centric
    loss: ppo
    return_target: gae
    gae_lambda: 0.95
    lambda_mode: macro
    faithful_last_target: false
    n_step_td: 5
    advantage_at: start
    faithful_bootstrap_time: false
    clip_ratio: 0.01
    n_epochs: 5
    n_minibatch: 1
    a_lr: 0.0003
    c_lr: 0.0003
    grad_clip_norm: 0.0
    ent_coef: 0.0
    c_target_update_freq: 32
    eps_start: 1.0
    eps_end: 0.05
    eps_stable_at: 20000
    actor_mlp:
    - 128
    - 64
    actor_rnn: 64
    critic_mlp:
    - 128
    - 64
    critic_rnn: 64
    time_emb: true
    time_emb_actor: true
    time_emb_dim: 2
    use_actor_ln: true
    use_attention: true
    n_heads: 2
    attn_dropout: 0.1
    attn_positions: 1024
    critic_dropout_always: true
    value_head: mean_linear
    use_popart: true
    popart_beta: 0.99999
    duplicate: false
  train:
    n_env: 8
    train_freq: 8
    collection: faithful
    eval_freq: 200
    eval_num_epi: 20
    checkpoint_every: 100
    torch_threads: 1
    deterministic: false
    max_iterations: 0
