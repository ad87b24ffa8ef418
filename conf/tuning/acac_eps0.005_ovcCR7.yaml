# @package _global_
# ACAC clip-ratio sensitivity on ovcCR7 (spec 4.3): replaces the env file's clip_ratio.
algo:
  clip_ratio: 0.005
