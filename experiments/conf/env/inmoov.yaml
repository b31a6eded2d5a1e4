# @package env
name: inmoov             # registered environment (envs.names())
episode_length: null  # time limit in env steps; null -> the env's default_config()
overrides: {}         # env constructor keys; see envs.default_config("inmoov")
