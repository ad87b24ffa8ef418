# @package _global_
# experiment=paper on ovcA11_N6: the ingredients start unchopped (no quirk Q1), the setting the paper's
# Large curves and finals match (env card: src/macmarl_envs/overcooked/__init__.py). The released
# code's start: experiment=default, or env.kwargs.unchopped_start=false.
env:
  kwargs:
    unchopped_start: true
