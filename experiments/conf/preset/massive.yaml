# @package ppo
# Thousands of envs and minibatches, like Brax's published Ant settings (4096 envs, batch 2048,
# unroll 5, 32 minibatches, 4 updates): the same 327,680 env steps and 32 x 4 SGD steps per
# epoch, collected as one 80-step rollout per env (GAE over 80 steps instead of 5).
preset: massive
num_envs: 4096
unroll_length: 80
num_minibatches: 32
update_epochs: 4
value_lr: 3.0e-4          # Brax uses one learning rate for both
gamma: 0.97               # Brax Ant discount
gae_lambda: 0.95          # Brax default
clip_eps: 0.3             # Brax default
target_kl: 0.0            # off, as in Brax (set e.g. 0.01 to enable early stopping)
entropy_coef: 1.0e-2      # Brax Ant
max_grad_norm: 1.0
reward_scaling: 10.0      # Brax Ant
obs_clip: 10.0            # |normalised obs| <= 10 (not in Brax): a feature constant so far (std
                          # clamped at 1e-6) normalises to ~1e5 when it first changes
policy_hidden: [32, 32, 32, 32]          # Brax PPO defaults
value_hidden: [256, 256, 256, 256, 256]
activation: swish
action_transform: tanh    # Brax squashes with tanh
init_log_std: 0.0
