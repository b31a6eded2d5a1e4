# @package logging
run_dir: null          # output directory; null -> runs/<env>/<timestamp> (Hydra's run dir)
tensorboard: true      # TensorBoard event files in <run_dir>/tb
progress: true         # progress bar (env steps, steps/s, mean return)
keep_checkpoints: 3    # newest checkpoints kept in <run_dir>/checkpoints
checkpoint_every: 1    # chunks between checkpoints (the last chunk is always saved)
plot: true             # learning-curve PNG <run_dir>/learning_curve.png at the end
