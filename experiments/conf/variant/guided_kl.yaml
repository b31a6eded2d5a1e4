# @package _global_
# The calibrated variant at PPO's looser target KLs (RESULTS.md, "PPO's target KL beside the
# separate steps"); add the calibrated variant at Table 2's 0.01 on the same demonstrations with
# '+variants.kmeans_h1={lfd:{ratio:0.4}}', and set the grid beside it with --reference:
#   python -m experiments.run env=hopper variant=guided_kl 'seed_list=[0,1,2,3,4,200,...,209]'
variants:
  kmeans_h1_kl03: {lfd: {ratio: 0.4}, ppo: {target_kl: 0.03}}
  kmeans_h1_kl10: {lfd: {ratio: 0.4}, ppo: {target_kl: 0.1}}
