# @package ppo
# The paper's setting (Table 2; SpinningUp-style PPO): ~4000 steps per epoch from a few envs,
# full-batch gradient iterations, KL early stopping of the policy updates. These are the
# defaults of demoppo_jax.config.PPOConfig (each key documented there), so nothing changes here.
preset: paper
