# @package _global_
# Demonstrations that are not all good (RESULTS.md, "What makes it work"): the selection (none,
# K-means H = 0.9, 0.5) and the advantage filter (td_positive) on a mixed dataset, e.g.
# make_demos ... mix.share=0.8 mix.policy=noise mix.noise_std=1.0 out=demos/hopper/sac100-noise1-80.npz
#   python -m experiments.run env=hopper variant=mixed lfd.demos=<that file> 'seed_list=[200,...]'
variants:
  none: {lfd: {ratio: 0.4, selection: none}}
  kmeans_h09: {lfd: {ratio: 0.4, threshold: 0.9}}
  kmeans_h05: {lfd: {ratio: 0.4, threshold: 0.5}}
  none_tdpos: {lfd: {ratio: 0.4, selection: none, advantage: td_positive}}
