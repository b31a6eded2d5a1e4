env:
  name: ant
  episode_length: null
  overrides: {}
  diverged_obs_limit: 1000000.0
ppo:
  preset: massive
  num_envs: 4096
  unroll_length: 80
  num_minibatches: 32
  update_epochs: 4
  policy_lr: 0.0003
  value_lr: 0.0003
  gamma: 0.97
  gae_lambda: 0.95
  clip_eps: 0.3
  target_kl: 0.0
  entropy_coef: 0.01
  max_grad_norm: 1.0
  reward_scaling: 10.0
  normalize_observations: true
  obs_clip: 10.0
  normalize_advantages: true
  policy_hidden:
  - 32
  - 32
  - 32
  - 32
  value_hidden:
  - 256
  - 256
  - 256
  - 256
  - 256
  activation: swish
  action_transform: tanh
  init_log_std: 0.0
  network_precision: default
lfd:
  ratio: 0.0
  demos: /tmp/r/ant.npz
  num_clusters: 8
  num_action_clusters: null
  threshold_mode: quantile
  threshold: 0.9
  kmeans_iters: 25
  kmeans_tol: 0.0001
  kmeans_init: kmeans++
  kmeans_max_points: 8192
  stop_epoch: 1000000
  schedule: constant
  decay: 0.97
  advantage: td
  advantage_constant: 1.0
  coef: 1.0
  action_limit: 0.995
logging:
  run_dir: /tmp/r/ant-massive-fig6
  tensorboard: false
  progress: false
  keep_checkpoints: 3
  checkpoint_every: 1000000
  plot: true
total_steps: 10000000000
epochs_per_chunk: 5
seed: 0
seeds: 3
lfd_sweep:
- 0.2
- 0.4
num_eval_envs: 16
num_devices: 1
resume: null
init_from: null
overwrite: false
matmul_precision: highest
time_limit_s: 290.0
