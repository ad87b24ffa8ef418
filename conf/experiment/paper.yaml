# @package _global_
# Exactly the paper's protocol: the per-env budget and hyperparameters, faithful collection
# (reset all copies at each collection, FIFO of train_freq episodes), reference evaluation.
experiment: paper
train:
  collection: faithful
