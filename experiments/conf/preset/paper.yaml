# @package ppo
# The paper's setting (Table 2; SpinningUp-style PPO): ~4000 steps per epoch from a few envs,
# full-batch gradient iterations, KL early stopping of the policy updates.
preset: paper
num_envs: 4               # parallel envs per seed
unroll_length: 1000       # steps per env per epoch -> |E| = 4000
num_minibatches: 1        # full-batch iterations
update_epochs: 40         # Table 2 "update interval": 40 policy + value iterations per epoch
policy_lr: 3.0e-4         # Table 2 policy learning rate (Adam)
value_lr: 1.0e-3          # Table 2 value-function learning rate (Adam)
gamma: 0.99               # Table 2 discount
gae_lambda: 0.97          # Table 2 GAE lambda
clip_eps: 0.2             # Table 2 clip ratio
target_kl: 0.01           # Table 2 target KL: stop policy updates once approx KL > 1.5 x 0.01
entropy_coef: 0.0         # no entropy bonus (SpinningUp)
max_grad_norm: 0.5        # global-norm clipping of each optimizer's gradient
reward_scaling: 1.0       # rewards x this before GAE
normalize_observations: true   # running mean/std inside the networks (saved with the policy)
obs_clip: null            # |normalised obs| clip; null = off (Brax's normaliser)
normalize_advantages: true     # standardise advantages over the batch
policy_hidden: [64, 64]   # policy MLP
value_hidden: [64, 64]    # value MLP
activation: tanh          # hidden activation
action_transform: clip    # Gaussian sample clipped to [-1, 1]; log-prob of the unclipped sample
init_log_std: -0.5        # initial log std (SpinningUp)
network_precision: default  # policy/value MLP matmuls (TF32 on GPUs); physics: matmul_precision
