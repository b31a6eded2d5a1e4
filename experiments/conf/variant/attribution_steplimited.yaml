# @package _global_
# The attribution grid for bodies whose PPO is step-limited (ant, humanoid: KL stop in 100 % of
# epochs at Table 2): the attribution variants plus PPO tuned the other way (a looser target KL,
# a smaller policy step).
#   python -m experiments.run env=ant variant=attribution_steplimited 'seed_list=[0,1,2,3,4,200,...]'
defaults:
  - attribution
  - _self_

variants:
  ppo_kl10: {lfd: {ratio: 0.0}, ppo: {target_kl: 0.1}}       # PPO tuning
  ppo_lr1e-4: {lfd: {ratio: 0.0}, ppo: {policy_lr: 0.0001}}  # PPO tuning
