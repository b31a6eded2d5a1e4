# @package lfd
# Behaviour-cloning pre-training of the policy (and the normaliser) on the demonstrations for
# bc_steps Adam steps, then plain PPO. lfd.ratio > 0 turns it on; its value is not used.
defaults:
  - default
  - _self_
method: bc_init
