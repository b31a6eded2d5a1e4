# @package lfd
# The paper's eq. 5 as written: the unclipped D_p term inside PPO's loss, one-step-TD advantages,
# H = the 0.9-quantile of E's distances, guidance off after 100 epochs. (The runs of
# experiments/results/table1 and fresh-seeds used these settings; the calibrated defaults differ.)
defaults:
  - default
  - _self_
term: unclipped
advantage: td
threshold: 0.9
stop_epoch: 100
