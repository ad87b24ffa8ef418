# @package _global_
# The paper's hyperparameters and budget (from env/<name>.yaml), reference collection protocol.
experiment: default
