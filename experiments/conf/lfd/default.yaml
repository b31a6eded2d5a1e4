# @package lfd
# Demonstration guidance (paper section III). ratio 0 = plain PPO (calibrated ratio: 0.4).
# term, advantage, threshold and stop_epoch are calibrated (experiments/results/RESULTS.md,
# Calibration): eq. 5 as written spends PPO's KL budget (KL stop in 95-100 % of epochs, hopper
# AUC 0.40-0.46x PPO's over 32 k steps); separate D_p steps with a constant advantage, H = E's
# largest distance and guidance throughout gave hopper AUC 1.96x PPO's over 112 k steps (seeds
# 0-4). `lfd=paper` selects the paper's settings.
# Every key and its default: demoppo_jax.config.LfDConfig.
