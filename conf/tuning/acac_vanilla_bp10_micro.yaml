# @package _global_
# acac_vanilla on bp10_micro: the environment file's n_step_TD (10 for BoxPushing-10, spec 9.1 / 9.2).
algo:
  n_step_td: 10
