# @package env
name: hopper             # registered environment (envs.names())
episode_length: null  # time limit in env steps; null -> the env's default_config()
overrides: {}         # env constructor keys, e.g. {ls_iterations: 4}; see envs.default_config("hopper")
