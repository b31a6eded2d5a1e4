# Issue 3 (+ issue 5's JAKA run) in ONE device call: PPO experts for ENVS trained side by side
# on the one GPU, each for at most T seconds of wall clock (time_limit_s: checkpointed stop),
# then 100 deterministic episodes recorded there. Per env, $OUT/<env>.tgz holds the exported
# policy (policy.msgpack + policy.json: re-record anywhere with expert.checkpoint=...), the
# learning curve, metrics.csv, summary.json, the make_demos log and, when small, the dataset.
#   usage: T=420 ENVS="ant humanoid hopper jaka" bash bench/gpu/experts.sh  (swimmer: done on CPU)
source ${PRELUDE:-bench/gpu/prelude.sh}  # PRELUDE=/dev/null: a CPU dry run with the venv
T=${T:-420}
ENVS=${ENVS:-ant humanoid hopper jaka}
COMMON='"logging.progress=false","logging.tensorboard=false","num_eval_envs=16","time_limit_s='$T'"'
declare -A OV=(  # expert.ppo_overrides per env (besides COMMON); make_demos adds preset=massive
  [ant]='"epochs_per_chunk=10"'
  # Brax's published Humanoid PPO settings on the massive preset's networks
  [humanoid]='"epochs_per_chunk=5","ppo.num_envs=2048","ppo.unroll_length=160","ppo.update_epochs=8","ppo.reward_scaling=0.1","ppo.entropy_coef=0.001"'
  # the paper's Table 2 PPO with 8x the envs and 4 minibatches (sequential 1000-step rollouts)
  [hopper]='"preset=paper","epochs_per_chunk=10","ppo.num_envs=32","ppo.num_minibatches=4"'
  [swimmer]='"preset=paper","epochs_per_chunk=10","ppo.num_envs=32","ppo.num_minibatches=4","ppo.gamma=0.9999"'
  [jaka]='"epochs_per_chunk=10","ppo.num_envs=1024","ppo.unroll_length=64"'
)
declare -A ENV_ARGS=([jaka]="env.episode_length=500")
for e in $ENVS; do
  (
    mkdir -p /tmp/x/$e
    timeout $((T + 150)) python3 -m experiments.make_demos env=$e ${ENV_ARGS[$e]:-} \
      expert.total_steps=1000000000 "expert.ppo_overrides=[$COMMON${OV[$e]:+,${OV[$e]}}]" \
      out=/tmp/x/$e/expert.npz expert.dir=/tmp/x/$e/expert_ppo > /tmp/x/$e/make_demos.log 2>&1
    echo "[$e] make_demos exit $?" >> /tmp/x/$e/make_demos.log
    if [ "$e" = jaka ] && [ -d /tmp/x/$e/expert_ppo/policy ]; then
      timeout 120 python3 bench/robot_distance.py /tmp/x/$e/expert_ppo/policy 16 >> /tmp/x/$e/make_demos.log 2>&1
    fi
  ) &
done
wait
for e in $ENVS; do
  d=/tmp/x/$e; cp $d/expert_ppo/{metrics.csv,learning_curve.png,summary.json,train_config.json} $d/ 2>/dev/null
  cp -r $d/expert_ppo/policy $d/ 2>/dev/null
  small=$(find $d -maxdepth 1 -name expert.npz -size -14M)
  tar czf $OUT/$e.tgz -C $d make_demos.log metrics.csv learning_curve.png summary.json \
    train_config.json policy $(basename -a $small 2>/dev/null) 2>/dev/null
  echo "=== $e"; grep -v -i -e warp -e "warn" -e "^ *$" $d/make_demos.log | tail -14
done
