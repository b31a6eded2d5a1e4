# python -m experiments.make_demos env=hopper [expert.algo=sac|ppo|scripted] [expert.checkpoint=<dir>]
defaults:
  - env: hopper
  - _self_

episodes: 100          # expert episodes recorded (paper: 100)
out: null              # dataset file; null -> demos/<env>/expert.npz
seed: 0                # seed of expert training and of the recorded episodes
max_parallel: 100      # envs rolled out at once while recording
overwrite: false       # replace an existing dataset (out) or train over an existing expert dir
mix:                   # demonstrations that are not all good (recorded in the file's header)
  share: 0.0           # share of the episodes from the bad policy, in [0, 1) (0: all expert)
  policy: noise        # noise: the expert's action + Gaussian noise (sigma noise_std), clipped |
                       # random: uniform actions in [-1, 1] | checkpoint: another policy's
                       # deterministic actions (mix.checkpoint: a weaker run of this env)
  noise_std: 1.0       # the noise's sigma (policy=noise)
  checkpoint: null     # policy=checkpoint: a run directory or exported policy of this env
  checkpoint_step: null  # policy=checkpoint: that run's checkpoint epoch (null: the newest)
expert:
  algo: ppo            # ppo: our trainer, `massive` preset | sac: Brax's SAC on our MJX env |
                       # scripted: the env's hand-written expert (jaka), no training
  checkpoint: null     # existing expert (our run dir for ppo, a make_demos expert dir for sac): skip training
  total_steps: 20000000  # expert training env steps
  scripted: {}         # keyword arguments of the scripted expert, e.g. +expert.scripted.safe_y=0.1
  dir: null            # where the expert is saved; null -> demos/<env>/expert_<algo>
  min_return: null     # warn when the expert's mean return is below this; null -> per-env default
  ppo_overrides: []    # extra experiments.run overrides for the PPO expert, e.g. ["ppo.num_envs=2048"]
  sac:                 # Brax SAC hyperparameters (Brax's published MuJoCo-style settings); the
                       # shipped hopper expert: reward_scaling=30 discounting=0.997 (BENCHMARKS.md)
    num_envs: 128
    batch_size: 512
    learning_rate: 6.0e-4
    discounting: 0.99
    reward_scaling: 1.0
    grad_updates_per_step: 32
    min_replay_size: 8192
    max_replay_size: 1048576
    normalize_observations: true
