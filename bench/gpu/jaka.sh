# JAKA press-the-button PPO runs on one GPU, side by side, each T seconds of training
# (time_limit_s: a checkpointed stop), then the exported policy and bench/robot_distance.py over
# N deterministic episodes. $OUT/<job>.tgz: log (with the robot_distance table), metrics.csv,
# learning curve, configs, exported policy/; the latest checkpoint in 15 MiB parts (files from $OUT
# are at most 16 MiB; 2048 envs' state is ~23 MB) $OUT/<job>-ckpt.tgz.NN: join them with
# `tar xzf <job>.tgz -C <dir>; cat <job>-ckpt.tgz.* | tar xz -C <dir>` (RESUME=<dir>: resume= them).
#   usage: T=130 [U=64 MB=4 N=96 ESEED=7 (the evaluation episodes' seed)] JOBS="jaka jaka-long" bash bench/gpu/jaka.sh
#   jobs: jaka, jaka-long, jaka-bonus (paper preset); jaka2k, jaka2k-g995 (2000-step
#   episodes, Brax-style minibatch PPO); jaka2k-lfd (jaka2k as DemoPPO, td_positive, on
#   100 scripted episodes recorded first, inside its T); jaka2k-calib (the same with the
#   calibrated lfd defaults at ratio 0.4); jaka2k-calib-ppo (jaka2k-calib on 100 episodes of the
#   shipped GPU PPO policy, as the paper took its demonstrations from a trained PPO model; that
#   policy sees the original 26-d observation, so this job and its PPO, jaka2k-orig, run the
#   original observation and reward: no link clearances); jaka2k-ft100, jaka2k-ft100cl40 (the CPU
#   PPO policy fine-tuned under contact_weight 100, and clearance_weight 40 too: #22's touched
#   bar; the settings of that policy's run); jaka2k-cpu-calib (jaka2k-calib at those settings);
#   RESUME=<dir>: the jobs with a folder there resume it; at most two at once (see experts.sh)
source ${PRELUDE:-bench/gpu/prelude.sh}
T=${T:-130}
U=${U:-250}  # paper-preset jobs: steps per env per epoch (short runs: 64, for more PPO epochs in T)
MB=${MB:-8}
N=${N:-96}
JOBS=${JOBS:-jaka jaka-long}
# the paper preset that reached 47 % pressed on the CPU (16 envs), with 64x the envs
PAPER="preset=paper ppo.num_envs=1024 ppo.unroll_length=$U ppo.num_minibatches=$MB
  ppo.update_epochs=10 epochs_per_chunk=10"
# Brax-style: many minibatch SGD steps per epoch, no KL stop (PPO on the paper preset was bounded
# by its number of epochs); rewards (up to ~19 per step) scaled to ~1
BRAX="preset=massive ppo.num_envs=2048 ppo.unroll_length=64 ppo.num_minibatches=32
  ppo.update_epochs=4 ppo.reward_scaling=0.1 epochs_per_chunk=10"
# per job: episode length and overrides. jaka-long: 500-step episodes, so the button is free
# again after the obstacle's sweep (the 250-step policy never presses when the obstacle comes)
declare -A EP=([jaka]=250 [jaka-long]=500 [jaka-bonus]=250 [jaka2k]=2000 [jaka2k-g995]=2000
  [jaka2k-lfd]=2000 [jaka2k-calib]=2000 [jaka2k-calib-ppo]=2000 [jaka2k-orig]=2000)
DEMOS=/tmp/r/scripted.npz  # the -lfd jobs' scripted demonstrations, recorded in the call
PPO_DEMOS=/tmp/r/ppo.npz  # jaka2k-calib-ppo's, from the shipped GPU policy
PPO_EXPERT=demos/jaka/ppo_2000steps_gpu/policy
ORIG="+env.overrides.clearance_obs=false +env.overrides.clearance_weight=0.0"  # that policy's env
declare -A ARGS=([jaka]="$PAPER" [jaka-long]="$PAPER"
  [jaka-bonus]="$PAPER ++env.overrides.press_bonus=50.0"
  [jaka2k]="$BRAX ppo.gamma=0.99" [jaka2k-g995]="$BRAX ppo.gamma=0.995"
  [jaka2k-lfd]="$BRAX ppo.gamma=0.99 lfd.ratio=0.2 lfd.advantage=td_positive lfd.stop_epoch=60
    lfd.demos=$DEMOS"
  [jaka2k-calib]="$BRAX ppo.gamma=0.99 lfd.ratio=0.4 lfd.action_limit=0.995 lfd.demos=$DEMOS"
  [jaka2k-calib-ppo]="$BRAX ppo.gamma=0.99 lfd.ratio=0.4 lfd.action_limit=0.995 lfd.demos=$PPO_DEMOS
    $ORIG" [jaka2k-orig]="$BRAX ppo.gamma=0.99 $ORIG")
# the CPU PPO run's settings (RESULTS.md, Fig. 5 JAKA); -ft: from its final policy (a fresh value)
CPU="preset=massive ppo.num_envs=1024 ppo.unroll_length=128 ppo.num_minibatches=32
  ppo.update_epochs=4 ppo.reward_scaling=0.1 ppo.gamma=0.99 epochs_per_chunk=10"
FT="$CPU init_from=demos/jaka/ppo_2000steps_cpu/policy +env.overrides.contact_weight=100.0"
ARGS[jaka2k-ft100]="$FT"
ARGS[jaka2k-ft100cl40]="$FT +env.overrides.clearance_weight=40.0"
ARGS[jaka2k-cpu-calib]="$CPU lfd.ratio=0.4 lfd.action_limit=0.995 lfd.demos=$DEMOS"
EP[jaka2k-ft100]=2000; EP[jaka2k-ft100cl40]=2000; EP[jaka2k-cpu-calib]=2000
COMMON="env=jaka total_steps=10000000000 logging.progress=false logging.tensorboard=false
  num_eval_envs=16"
mkdir -p /tmp/r
one() {
  local j=$1 d=/tmp/r/$1
  if [ -n "$RESUME" ] && [ -d "$RESUME/$j" ]; then  # continue a carried run dir (its settings)
    cp -r $RESUME/$j $d && rm -rf $d/policy && timeout $((T + 90)) python3 -m experiments.run resume=$d time_limit_s=$T \
      > /tmp/r/$j.log 2>&1
  else
    local t=$T t0=$SECONDS
    if [[ $j == *-lfd || $j == *-calib ]]; then  # record the demonstrations first, on the same 2000-step episodes
      timeout 200 python3 -m experiments.make_demos env=jaka expert.algo=scripted \
        env.episode_length=${EP[$j]} out=$DEMOS overwrite=true > /tmp/r/$j.demos.log 2>&1
      t=$((T - SECONDS + t0))
    elif [[ $j == *-ppo ]]; then
      timeout 200 python3 -m experiments.make_demos env=jaka expert.checkpoint=$PPO_EXPERT $ORIG \
        env.episode_length=${EP[$j]} out=$PPO_DEMOS overwrite=true > /tmp/r/$j.demos.log 2>&1
      t=$((T - SECONDS + t0))
    fi
    timeout $((t + 90)) python3 -m experiments.run $COMMON ${ARGS[$j]} \
      env.episode_length=${EP[$j]} time_limit_s=$t logging.run_dir=$d > /tmp/r/$j.log 2>&1
  fi
  python3 -c "from demoppo_jax import checkpoint as c; c.export_policy('$d', '$d/policy')" \
    >> /tmp/r/$j.log 2>&1
  pack $j  # once before the evaluation too, in case the call's time runs out during it
  timeout 120 python3 bench/robot_distance.py $d/policy $N --seed=${ESEED:-7} >> /tmp/r/$j.log 2>&1
  pack $j
}
pack() {
  tar czf $OUT/$1.tgz -C /tmp/r $1.log $(cd /tmp/r && ls -d $1.demos.log $1/metrics.csv \
    $1/learning_curve.png $1/summary.json $1/train_config.json $1/config.yaml $1/policy 2>/dev/null)
  local last=$(ls /tmp/r/$1/checkpoints 2>/dev/null | sort -n | tail -1)
  rm -f $OUT/$1-ckpt.tgz.*
  [ -n "$last" ] && tar czf - -C /tmp/r $1/checkpoints/$last | split -b 15M -d - $OUT/$1-ckpt.tgz.
}
for j in $JOBS; do one $j & done
wait
for j in $JOBS; do echo "=== $j"; grep -v -i -e warp -e warn -e "^ *$" /tmp/r/$j.log | tail -14; done
