# @package lfd
# DAPG (Rajeswaran et al. 2018) on PPO: every sampled demo frame in PPO's loss with weight
# dapg_lambda0 * dapg_lambda1^epoch (x E's largest advantage: dapg_weight=paper), no selection.
# Add lfd.bc_pretrain=true for the original's behaviour-cloning start.
defaults:
  - default
  - _self_
method: dapg
term: unclipped
