# Primary config: the defaults list and what the CLI changes. Each key's default and meaning is
# written once: demoppo_jax/config.py (ppo, lfd, run keys) or experiments/schema.py (CLI keys);
# group files carry only what they change. `python -m experiments.run --cfg job` prints it all.
defaults:
  - run_schema
  - env: hopper
  - preset: paper
  - lfd: default
  - logging: default
  - variant: null     # a named grid of variants (variant/attribution.yaml), one program
  - _self_
  - override hydra/job_logging: none
  - override hydra/hydra_logging: none

total_steps: 120000   # the CLI's main job is short (TrainConfig's default: 200 k)
hydra:
  run:
    dir: .
  output_subdir: null   # Hydra writes nothing itself: the run dir is ours (logging.run_dir)
  job:
    chdir: false        # stay in the launch directory
