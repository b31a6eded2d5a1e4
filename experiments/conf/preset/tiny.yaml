# @package ppo
# A few envs and short rollouts: smoke tests and CI only.
preset: tiny
num_envs: 2
unroll_length: 16
num_minibatches: 2
update_epochs: 2
policy_hidden: [16, 16]
value_hidden: [16, 16]
