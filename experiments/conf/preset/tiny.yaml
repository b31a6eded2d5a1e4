# @package ppo
# A few envs and short rollouts: smoke tests and CI only.
preset: tiny
num_envs: 2
unroll_length: 16
num_minibatches: 2
update_epochs: 2
policy_lr: 3.0e-4
value_lr: 1.0e-3
gamma: 0.99
gae_lambda: 0.97
clip_eps: 0.2
target_kl: 0.01
entropy_coef: 0.0
max_grad_norm: 0.5
reward_scaling: 1.0
normalize_observations: true
obs_clip: null            # |normalised obs| clip; null = off (Brax's normaliser)
normalize_advantages: true
policy_hidden: [16, 16]
value_hidden: [16, 16]
activation: tanh
action_transform: clip
init_log_std: -0.5
network_precision: default  # policy/value MLP matmuls (TF32 on GPUs); physics: matmul_precision
