# @package _global_
# Exactly the paper's protocol: the per-env budget and hyperparameters, faithful collection
# (reset all copies at each collection, FIFO of train_freq episodes), reference evaluation.
# Per-env rows: experiment/per_env/paper_<env>.yaml (the Large maps start their ingredients
# unchopped, as the paper's Large runs did; experiment=default keeps the released code's start).
experiment: paper
train:
  collection: faithful
