# Fig. 5 on JAKA with more seeds: PPO and the calibrated DemoPPO (ratio 0.4, lfd.action_limit
# 0.995) as one vmapped program, SEEDS seeds from SEED, the settings of RESULTS.md's CPU runs
# (1024 envs x 128 steps per run, 2000-step episodes); demonstrations: 100 episodes of the shipped
# CPU PPO policy, recorded first on the device. Training stops at a chunk boundary before
# DEADLINE (epoch seconds; default now + T), leaving EVAL_S for exporting every run's policy and
# bench/robot_distance.py --runs=all over N held-out episodes (seed 11).
#   usage: DEADLINE=$(( $(date +%s) + 560 )) bash bench/gpu/jaka_fig5.sh
#   PRELUDE=/dev/null T=400 EVAL_S=120 EPISODES=2 N=2 EXTRA="ppo.num_envs=8 ppo.unroll_length=16
#     ppo.num_minibatches=2 epochs_per_chunk=2" bash bench/gpu/jaka_fig5.sh   # a CPU dry run
#   $OUT/jaka-fig5.tgz: logs, metrics.csv, configs, summary.json, curve, policies (no checkpoint:
#   4 runs' state is ~38 MB, more than a call can carry back in)
source ${PRELUDE:-bench/gpu/prelude.sh}
OUT=${OUT:-/tmp/jaka-fig5-out}; R=/tmp/jf; rm -rf $R; mkdir -p $OUT $R
DEADLINE=${DEADLINE:-$(($(date +%s) + ${T:-560}))}
SEEDS=${SEEDS:-2}; SEED=${SEED:-1}; N=${N:-96}; EVAL_S=${EVAL_S:-150}
CHUNK_S=${CHUNK_S:-60}  # one chunk's time: the limit is checked after each chunk
left() { echo $((DEADLINE - $(date +%s))); }
t0=$SECONDS
timeout 200 python3 -m experiments.make_demos env=jaka expert.checkpoint=demos/jaka/ppo_2000steps_cpu/policy \
  env.episode_length=2000 episodes=${EPISODES:-100} out=$R/demos.npz > $R/demos.log 2>&1
echo "demos: exit $? after $((SECONDS - t0)) s; $(sha256sum $R/demos.npz | cut -c1-16)" | tee -a $R/demos.log
limit=$(($(left) - EVAL_S - CHUNK_S))
echo "training: time_limit_s=$limit" | tee $R/run.log
timeout -k 20 $((limit + CHUNK_S + 60)) python3 -m experiments.run env=jaka preset=massive \
  ppo.num_envs=1024 ppo.unroll_length=128 ppo.num_minibatches=32 ppo.update_epochs=4 \
  ppo.reward_scaling=0.1 ppo.gamma=0.99 epochs_per_chunk=10 total_steps=60000000 num_eval_envs=16 \
  env.episode_length=2000 seeds=$SEEDS seed=$SEED 'lfd_sweep=[0,0.4]' lfd.action_limit=0.995 \
  lfd.demos=$R/demos.npz logging.progress=false logging.tensorboard=false logging.keep_checkpoints=1 \
  $EXTRA time_limit_s=$limit logging.run_dir=$R/run >> $R/run.log 2>&1
echo "training: exit $? after $((SECONDS - t0)) s" | tee -a $R/run.log
pack() {
  tar czf $OUT/jaka-fig5.tgz -C $R demos.log run.log $(cd $R && ls -d eval.log run/metrics.csv \
    run/learning_curve.png run/summary.json run/train_config.json run/config.yaml run/policy-* 2>/dev/null)
}
python3 -c "
from demoppo_jax import checkpoint as c
for r in range($SEEDS * 2): c.export_policy('$R/run', '$R/run/policy-%d' % r, run=r)
" >> $R/run.log 2>&1
pack
timeout $(($(left) > 10 ? $(left) : 10)) python3 bench/robot_distance.py $R/run $N --seed=11 --runs=all \
  > $R/eval.log 2>&1
echo "eval: exit $? after $((SECONDS - t0)) s" | tee -a $R/eval.log
pack
grep -v -i -e warp -e warn -e "^ *$" $R/run.log | tail -8; tail -12 $R/eval.log
