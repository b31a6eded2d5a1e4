env:
  name: hopper
  episode_length: null
  overrides:
    solver_iterations: 1
    ls_iterations: 4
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
  demos: demos/hopper/sac100-random-80.npz
  method: kmeans
  selection: kmeans
  num_clusters: 8
  num_action_clusters: null
  threshold_mode: quantile
  threshold: 1.0
  kmeans_iters: 25
  kmeans_tol: 0.0001
  kmeans_init: kmeans++
  kmeans_max_points: 8192
  stop_epoch: 1000000
  schedule: constant
  decay: 0.97
  advantage: constant
  advantage_constant: 1.0
  coef: 1.0
  term: separate
  holdout: 0.02
  action_limit: 1.0
  bc_pretrain: false
  bc_steps: 2000
  bc_batch: 256
  bc_lr: 0.001
  dapg_lambda0: 0.01
  dapg_lambda1: 0.95
  dapg_weight: paper
logging:
  run_dir: runs/hopper-random-80
  tensorboard: false
  progress: false
  keep_checkpoints: 1
  checkpoint_every: 1
  plot: false
total_steps: 1000000
epochs_per_chunk: 10
seed: 0
seeds: 1
seed_list:
- 200
- 201
- 202
- 203
- 204
- 205
- 206
- 207
- 208
- 209
lfd_sweep: []
sweep:
  lfd:
    ratio: null
    demos: null
    method: null
    selection: null
    num_clusters: null
    num_action_clusters: null
    threshold_mode: null
    threshold: null
    kmeans_iters: null
    kmeans_tol: null
    kmeans_init: null
    kmeans_max_points: null
    stop_epoch: null
    schedule: null
    decay: null
    advantage: null
    advantage_constant: null
    coef: null
    term: null
    holdout: null
    action_limit: null
    bc_pretrain: null
    bc_steps: null
    bc_batch: null
    bc_lr: null
    dapg_lambda0: null
    dapg_lambda1: null
    dapg_weight: null
  ppo:
    num_envs: null
    unroll_length: null
    num_minibatches: null
    update_epochs: null
    policy_lr: null
    value_lr: null
    gamma: null
    gae_lambda: null
    clip_eps: null
    target_kl: null
    entropy_coef: null
    max_grad_norm: null
    reward_scaling: null
    normalize_observations: null
    obs_clip: null
    normalize_advantages: null
    policy_hidden: null
    value_hidden: null
    activation: null
    action_transform: null
    init_log_std: null
    network_precision: null
variants:
  none:
    lfd:
      ratio: 0.4
      selection: none
  kmeans_h09:
    lfd:
      ratio: 0.4
      threshold: 0.9
  none_tdpos:
    lfd:
      ratio: 0.4
      selection: none
      advantage: td_positive
num_eval_envs: 4
num_devices: 1
resume: null
init_from: null
overwrite: false
matmul_precision: highest
time_limit_s: 4000.0
compilation_cache_dir: ~/.cache/demoppo_jax/xla
