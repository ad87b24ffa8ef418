# Shared by the algorithms of the one-epoch TD learner (algo.loss: vanilla): ACAC-Vanilla,
# Mac-NIACC, Mac-IAICC. That learner reads no PPO setting, so n_epochs and clip_ratio go back to
# the schema's values after the env file's ACAC rows; setting either, or ent_coef, away from them
# fails at start-up (the learner registry in macmarl/algorithms/factory.py says who reads what).
n_epochs: 2
clip_ratio: 0.05
