# Experts and their demonstrations in one device call: experts for JOBS trained side by side on
# the one GPU, each for at most T seconds of wall clock (PPO: time_limit_s, a checkpointed stop;
# SAC: a step budget), then 100 deterministic episodes recorded there. Per job, $OUT/<job>.tgz holds
# the exported policy (PPO: policy/ = policy.msgpack + policy.json; SAC: params.pkl + expert.json;
# re-record anywhere with expert.checkpoint=...), learning curve, metrics, the make_demos log and,
# when small, the dataset.
#   usage: T=380 JOBS="hopper-sac ant" bash bench/gpu/experts.sh   (JAKA training: bench/gpu/jaka.sh)
#   jobs: ant, humanoid, hopper, swimmer (PPO with the overrides below), hopper-sac and
#   probe_reach-sac (SAC); a job <env>-<suffix> trains env <env>, and any other env name is PPO
#   with only the common overrides. JOBS defaults to $ENVS, else "hopper-sac ant".
# Jobs share the GPU by time-slicing: throughput-bound ones (ant, humanoid) starve
# latency-bound ones (hopper's 1000-step sequential rollouts, SAC) - run at most two at once.
source ${PRELUDE:-bench/gpu/prelude.sh}  # PRELUDE=/dev/null: a CPU dry run with the venv
T=${T:-380}
JOBS=${JOBS:-${ENVS:-hopper-sac ant}}
COMMON='"logging.progress=false","logging.tensorboard=false","num_eval_envs=16","time_limit_s='$T'"'
declare -A OV=(  # expert.ppo_overrides per job, else per env (besides COMMON; make_demos adds preset=massive)
  [ant]='"epochs_per_chunk=10"'
  # Brax's published Humanoid PPO settings on the massive preset's networks
  [humanoid]='"epochs_per_chunk=5","ppo.num_envs=2048","ppo.unroll_length=160","ppo.update_epochs=8","ppo.reward_scaling=0.1","ppo.entropy_coef=0.001"'
  # the paper's Table 2 PPO with 8x the envs and 4 minibatches (sequential 1000-step rollouts)
  [hopper]='"preset=paper","epochs_per_chunk=10","ppo.num_envs=32","ppo.num_minibatches=4"'
  [swimmer]='"preset=paper","epochs_per_chunk=10","ppo.num_envs=32","ppo.num_minibatches=4","ppo.gamma=0.9999"'
)
# extra make_demos arguments per job; a job named <env>-<suffix> runs env <env>
declare -A ARGS=(
  # Brax's published SAC settings for Hopper (reward scale 30, discount 0.997)
  [probe_reach-sac]="expert.algo=sac expert.total_steps=${SAC_STEPS:-1000000}"
  [hopper-sac]="expert.algo=sac expert.total_steps=${SAC_STEPS:-1000000} expert.sac.reward_scaling=30 expert.sac.discounting=0.997"
)
for j in $JOBS; do
  e=${j%%-*}; ov=${OV[$j]:-${OV[$e]:-}}
  (
    mkdir -p /tmp/x/$j
    timeout $((T + 150)) python3 -m experiments.make_demos env=$e ${ARGS[$j]:-expert.total_steps=1000000000} \
      "expert.ppo_overrides=[$COMMON${ov:+,$ov}]" \
      out=/tmp/x/$j/expert.npz expert.dir=/tmp/x/$j/expert > /tmp/x/$j/make_demos.log 2>&1
    echo "[$j] make_demos exit $?" >> /tmp/x/$j/make_demos.log
  ) &
done
wait
for j in $JOBS; do
  d=/tmp/x/$j; x=$d/expert
  cp $x/{metrics.csv,learning_curve.png,summary.json,train_config.json,params.pkl,expert.json} $d/ 2>/dev/null
  cp -r $x/policy $d/ 2>/dev/null
  small=$(find $d -maxdepth 1 -name expert.npz -size -14M)
  tar czf $OUT/$j.tgz -C $d $(cd $d && ls -d make_demos.log metrics.csv learning_curve.png summary.json \
    train_config.json params.pkl expert.json policy 2>/dev/null) $(basename -a $small 2>/dev/null)
  echo "=== $j"; grep -v -i -e warp -e "warn" -e "^ *$" $d/make_demos.log | tail -14
done
