# Reproduction (experiments/results/): Brax-scale PPO vs DemoPPO rows in ONE device call. Per job:
# 100 demonstration episodes recorded on the machine from the shipped expert policy, then
# `seeds=3 lfd_sweep='[0,0.2]'` (PPO and DemoPPO in one vmapped program) for T seconds of wall
# clock after the recording (time_limit_s: a checkpointed stop at a chunk boundary, every run at the same step).
# $OUT/<job>.tgz: metrics.csv, config.yaml, train_config.json, summary.json, learning_curve.png,
# the logs. Checkpoints stay behind: 12-25 k envs' simulator state is far above what $OUT returns,
# so each job is sized to finish inside one call.
#   usage: T=440 JOBS="ant-massive humanoid-massive" bash bench/gpu/repro.sh
#   jobs: ant-massive, humanoid-massive, humanoid-massive-tdpos, ant-massive-fig6 (lfd=paper);
#   ant-massive-calib, humanoid-massive-calib (the calibrated lfd defaults, lfd_sweep=[0,0.4])
#   PRELUDE=/dev/null T=60 EPISODES=2 EXTRA="ppo.num_envs=8 ppo.unroll_length=8" bash bench/gpu/repro.sh
#   (a CPU dry run with the venv)
source ${PRELUDE:-bench/gpu/prelude.sh}
T=${T:-440}
JOBS=${JOBS:-ant-massive humanoid-massive}
OUT=${OUT:-/tmp/repro-out}; mkdir -p $OUT /tmp/r
COMMON="preset=massive seeds=3 lfd_sweep=[0,0.2] total_steps=10000000000 num_eval_envs=16
  logging.progress=false logging.tensorboard=false logging.checkpoint_every=1000000"
# lfd.action_limit=0.995: the tanh policy's likelihood target for a saturated demo action is
# atanh(0.995) = 3.0 instead of atanh(1 - eps) = 7.25 (README, DemoPPO step 4)
declare -A ARGS=(
  [ant-massive]="env=ant epochs_per_chunk=5 lfd.action_limit=0.995"
  # Brax's published Humanoid PPO settings, as the shipped humanoid expert was trained
  [humanoid-massive]="env=humanoid epochs_per_chunk=5 ppo.num_envs=2048 ppo.unroll_length=160
    ppo.update_epochs=8 ppo.reward_scaling=0.1 ppo.entropy_coef=0.001 lfd.action_limit=0.995"
)
# the signed-TD D_p term runs away on humanoid without a KL stop (non-finite at epoch 2, RESULTS.md):
# the same with only positive advantages
ARGS[humanoid-massive-tdpos]="${ARGS[humanoid-massive]} lfd.advantage=td_positive"
# Fig. 6 at Brax scale: ratios 0.2 and 0.4, guidance for the whole run (PPO: ant-massive's)
ARGS[ant-massive-fig6]="${ARGS[ant-massive]} lfd_sweep=[0.2,0.4] lfd.stop_epoch=1000000"
# the calibrated defaults (separate D_p steps, constant advantage, H = 1.0, guided throughout) at
# their ratio 0.4; every other job runs eq. 5 as written (lfd=paper)
ARGS[ant-massive-calib]="${ARGS[ant-massive]} lfd_sweep=[0,0.4]"
ARGS[humanoid-massive-calib]="${ARGS[humanoid-massive]} lfd_sweep=[0,0.4]"
one() {
  local j=$1 e=${1%%-*} d=/tmp/r/$1 t0=$SECONDS lfd=paper
  [[ $j == *-calib ]] && lfd=default
  [[ -n ${ARGS[$j]+x} ]] || { echo "unknown job $j; jobs: ${!ARGS[*]}"; return 2; }
  timeout 200 python3 -m experiments.make_demos env=$e expert.checkpoint=demos/$e/expert_ppo/policy \
    episodes=${EPISODES:-100} out=/tmp/r/$e.npz overwrite=true > /tmp/r/$j.demos.log 2>&1
  timeout $((T + 120)) python3 -m experiments.run $COMMON lfd=$lfd ${ARGS[$j]} lfd.demos=/tmp/r/$e.npz $EXTRA \
    time_limit_s=$T logging.run_dir=$d > /tmp/r/$j.log 2>&1
  echo "[$j] exit $? after $((SECONDS - t0)) s" >> /tmp/r/$j.log
  tar czf $OUT/$j.tgz -C /tmp/r $j.log $j.demos.log $(cd /tmp/r && ls -d $j/metrics.csv \
    $j/config.yaml $j/train_config.json $j/summary.json $j/learning_curve.png 2>/dev/null)
}
for j in $JOBS; do one $j & done
wait
for j in $JOBS; do echo "=== $j"; grep -v -i -e warp -e warn -e "^ *$" /tmp/r/$j.demos.log | tail -4
  grep -v -i -e warp -e warn -e "^ *$" /tmp/r/$j.log | tail -6; done
