# @package env
defaults:
  - _schema  # episode_length, overrides, diverged_obs_limit (experiments/schema.py, EnvSchema)
  - _self_
name: swimmer             # registered environment (envs.names())
# env.overrides: constructor keys, envs.default_config("swimmer")
