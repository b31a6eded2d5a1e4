# @package _global_
# The calibrated variant at PPO's looser target KLs, to set beside an attribution grid (its
# kmeans_h1 at Table 2's 0.01 and its tuned PPO) with experiments.attribution --reference:
#   python -m experiments.run env=hopper variant=guided_kl 'seed_list=[0,1,2,3,4,200,...,209]'
variants:
  kmeans_h1_kl03: {lfd: {ratio: 0.4}, ppo: {target_kl: 0.03}}
  kmeans_h1_kl10: {lfd: {ratio: 0.4}, ppo: {target_kl: 0.1}}
