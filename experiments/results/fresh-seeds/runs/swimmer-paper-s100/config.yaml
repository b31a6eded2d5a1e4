env:
  name: swimmer
  episode_length: null
  overrides: {}
  diverged_obs_limit: 1000000.0
ppo:
  preset: paper
  num_envs: 4
  unroll_length: 1000
  num_minibatches: 1
  update_epochs: 40
  policy_lr: 0.0003
  value_lr: 0.001
  gamma: 0.99
  gae_lambda: 0.97
  clip_eps: 0.2
  target_kl: 0.01
  entropy_coef: 0.0
  max_grad_norm: 0.5
  reward_scaling: 1.0
  normalize_observations: true
  obs_clip: null
  normalize_advantages: true
  policy_hidden:
  - 64
  - 64
  value_hidden:
  - 64
  - 64
  activation: tanh
  action_transform: clip
  init_log_std: -0.5
  network_precision: default
lfd:
  ratio: 0.0
  demos: demos/swimmer/ppo100.npz
  num_clusters: 8
  num_action_clusters: null
  threshold_mode: quantile
  threshold: 0.9
  kmeans_iters: 25
  kmeans_tol: 0.0001
  kmeans_init: kmeans++
  kmeans_max_points: 8192
  stop_epoch: 100
  schedule: constant
  decay: 0.97
  advantage: td
  advantage_constant: 1.0
  coef: 1.0
  action_limit: 1.0
logging:
  run_dir: runs/repro/swimmer-paper-s100
  tensorboard: false
  progress: false
  keep_checkpoints: 3
  checkpoint_every: 1
  plot: true
total_steps: 1000000
epochs_per_chunk: 10
seed: 100
seeds: 5
lfd_sweep:
- 0.0
- 0.2
num_eval_envs: 4
num_devices: 1
resume: null
init_from: null
overwrite: false
matmul_precision: highest
time_limit_s: 1860.0
