# @package _global_
# Swimmer's evaluation gap: beside the separate demo steps PPO's own updates are cut by its KL
# stop (RESULTS.md, "What makes it work"). The calibrated variant at looser PPO target KLs, so
# that PPO keeps its updates, beside PPO and the calibrated variant at Table 2.
#   python -m experiments.run env=swimmer variant=swimmer_kl 'seed_list=[0,1,2,3,4]'
variants:
  ppo: {lfd: {ratio: 0.0}}                                   # PPO, Table 2
  kmeans_h1: {lfd: {ratio: 0.4}}                             # calibrated DemoPPO
  kmeans_h1_kl03: {lfd: {ratio: 0.4}, ppo: {target_kl: 0.03}}
  kmeans_h1_kl10: {lfd: {ratio: 0.4}, ppo: {target_kl: 0.1}}
