# @package lfd
# PPO's loss plus coef * decay^epoch x the BC negative log-likelihood of ratio * |E| uniformly
# drawn demo frames (no selection).
defaults:
  - default
  - _self_
method: bc_aux
term: unclipped
