# Primary config: only the defaults list. Every key is documented in its group file and in
# experiments/schema.py; `python -m experiments.run --cfg job` prints the resolved config.
defaults:
  - run_schema
  - env: hopper
  - preset: paper
  - lfd: default
  - logging: default
  - _self_
  - override hydra/job_logging: none
  - override hydra/hydra_logging: none

total_steps: 120000   # env steps per seed (rounded up to whole chunks)
epochs_per_chunk: 5   # epochs per compiled lax.scan chunk; eval/log/checkpoint between chunks
seed: 0               # base seed; seed i of `seeds` uses seed + i
seeds: 1              # independent seeds trained in one vmapped program
lfd_sweep: []         # extra lfd.ratio values vmapped alongside the seeds (e.g. [0, 0.2])
num_eval_envs: 4      # deterministic-policy eval episodes after every chunk (0 = off)
num_devices: 1        # data-parallel devices: envs sharded over a 1-D device mesh
resume: null          # run directory to continue from its newest readable checkpoint
overwrite: false      # allow a new run in a directory that already holds another run
matmul_precision: highest  # jax_default_matmul_precision (MJX physics needs full fp32 matmuls);
                           # the policy/value MLPs use ppo.network_precision instead
time_limit_s: null    # wall-clock budget (s, compile included): after the chunk that passes it,
                      # checkpoint and stop with status "time_limit" (exit 0; resume= continues)
compilation_cache_dir: ~/.cache/demoppo_jax/xla  # JAX's persistent compilation cache: a resumed
                      # or repeated run loads its compiled programs from here; null = off

hydra:
  run:
    dir: .
  output_subdir: null   # Hydra writes nothing itself: the run dir is ours (logging.run_dir)
  job:
    chdir: false        # stay in the launch directory
