# @package _global_
# The attribution grid (RESULTS.md, "What makes it work"): every variant below x the seeds as
# one vmapped program. Each is a composition of selection (lfd.selection, lfd.threshold) x
# weight (lfd.advantage) x form (lfd.term), on top of lfd=default (ratio 0.4 when guided).
# Candidates marked "tuning" are chosen on seeds 0-4 only and reported on the fresh seeds.
#   python -m experiments.run env=hopper variant=attribution 'seed_list=[0,1,2,3,4,200,...]'
variants:
  ppo: {lfd: {ratio: 0.0}}                                   # PPO, Table 2
  ppo_kl03: {lfd: {ratio: 0.0}, ppo: {target_kl: 0.03}}      # PPO tuning
  ppo_lr1e-3: {lfd: {ratio: 0.0}, ppo: {policy_lr: 0.001}}   # PPO tuning
  kmeans_h1: {lfd: {ratio: 0.4}}                             # calibrated DemoPPO: H = 1.0
  none: {lfd: {ratio: 0.4, selection: none}}                 # every sampled frame
  kmeans_h09: {lfd: {ratio: 0.4, threshold: 0.9}}            # a filter that binds
  kmeans_h05: {lfd: {ratio: 0.4, threshold: 0.5}}
  none_tdpos: {lfd: {ratio: 0.4, selection: none, advantage: td_positive}}  # advantage filter
  none_adaptive: {lfd: {ratio: 0.4, selection: none, advantage: adaptive}}
  bcaux_sep: {lfd: {ratio: 0.4, selection: none, advantage: decayed}}  # PPO + BC, separate
  dapg_sep: {lfd: {ratio: 0.4, selection: none, advantage: dapg}}      # DAPG, separate
  bcaux_loss_c03: {lfd: {ratio: 0.4, selection: none, advantage: decayed, term: unclipped, coef: 0.3}}  # tuning
  bcaux_loss_c01: {lfd: {ratio: 0.4, selection: none, advantage: decayed, term: unclipped, coef: 0.1}}  # tuning
  bcaux_loss_c003: {lfd: {ratio: 0.4, selection: none, advantage: decayed, term: unclipped, coef: 0.03}}  # tuning
  paper: {lfd: {ratio: 0.2, threshold: 0.9, advantage: td, term: unclipped, stop_epoch: 100}}  # eq. 5 as written
