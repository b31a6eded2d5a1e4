# @package lfd
# Demonstration guidance (paper section III). ratio 0 = plain PPO (calibrated ratio: 0.4).
# term, advantage, threshold and stop_epoch are calibrated (experiments/results/RESULTS.md,
# Calibration): eq. 5 as written spends PPO's KL budget (KL stop in 95-100 % of epochs, hopper
# AUC 0.40-0.46x PPO's over 32 k steps); separate D_p steps with a constant advantage, H = E's
# largest distance and guidance throughout gave hopper AUC 1.96x PPO's over 112 k steps (seeds
# 0-4). `lfd=paper` selects the paper's settings.
ratio: 0.0                # demo frames sampled per epoch as a fraction of |E| (paper: 0.2; ablation 0.4)
demos: null               # dataset path; null -> demos/<env>/expert.npz
num_clusters: 8           # K of the K-means over E's normalised observations
num_action_clusters: null # K over E's actions; null -> num_clusters
threshold_mode: quantile  # quantile: H = q-quantile of E's own distances to their centroids; absolute: H in normalised units
threshold: 1.0            # q (quantile mode) or H (absolute mode); 1.0 = the largest of E's distances
kmeans_iters: 25          # Lloyd iteration cap
kmeans_tol: 1.0e-4        # stop once the largest centroid shift is below this
kmeans_init: kmeans++     # kmeans++ | random
kmeans_max_points: 8192   # K-means sees a uniform subsample of E of at most this many frames
stop_epoch: 1000000       # guidance switched off from this epoch on (1000000: the whole run)
schedule: constant        # ratio while on: constant | linear (to 0 at stop_epoch) | exponential
decay: 0.97               # per-epoch factor of the exponential schedule
advantage: constant       # D_p advantage: td (critic 1-step TD, standardised like E's TD) | td_positive | constant (DAPG-style)
advantage_constant: 1.0   # the advantage of every D_p frame in constant mode
coef: 1.0                 # weight of the D_p term in the policy loss (eq. 5 uses 1)
term: separate            # D_p term: unclipped (eq. 5) | clipped (PPO surrogate vs pi_old) |
                          # separate (own steps after PPO's, with its own KL budget)
holdout: 0.02             # share of demo frames (the last) never sampled: lfd/holdout_logprob
action_limit: 1.0         # demo actions clipped to +-this as likelihood targets only (a tanh policy's
                          # target for a saturated +-1 is atanh(limit): 0.995 -> 3.0, 1.0 -> 7.25)
