# The attribution grid (experiments/conf/variant/$VARIANT.yaml: every variant x SEEDS as one
# vmapped program; attribution_steplimited for ant and humanoid), paper preset, a fixed MJX
# solver budget (Brax's bodies 1 iteration x 4 line-search steps, swimmer 2 x 8), STEPS env
# steps per run. Demonstrations carried (DEMOS) or, when absent, recorded on
# the host CPU first. Stops before DEADLINE at a chunk boundary (time_limit_s); $OUT/$JOB.tgz
# holds the run directory with its newest checkpoint: the next call continues it with
# RESUME=<its unpacked run directory>.
#   usage: DEADLINE=$(( $(date +%s) + 560 )) ENV_NAME=hopper bash bench/gpu/attribution.sh
#   again on the same (warm) machine: the run in /tmp/attr continues; on a fresh one, with
#          DEADLINE=... RESUME=runs/attr/hopper-attribution bash bench/gpu/attribution.sh
#   PRELUDE=/dev/null DEADLINE=$(( $(date +%s) + 300 )) STEPS=8000 SEEDS='[0,1]' bash bench/gpu/attribution.sh
#   a mixed-demonstration grid: VARIANT=mixed SEEDS=[200,...] JOB=ant-mixed-noise1-80
#     DEMOS=demos/ant/ppo100-noise1-80.npz DEMO_EXTRA="mix.share=0.8 mix.policy=noise mix.noise_std=1.0"
source ${PRELUDE:-bench/gpu/prelude.sh}
ENV_NAME=${ENV_NAME:-hopper}; OUT=${OUT:-/tmp/attribution-out}; JOB=${JOB:-$ENV_NAME-attribution}
STEPS=${STEPS:-1000000}; SEEDS=${SEEDS:-[0,1,2,3,4,200,201,202,203,204,205,206,207,208,209]}
R=/tmp/attr/$JOB; mkdir -p $OUT /tmp/attr
# Brax's bodies take their fixed solver budget; swimmer 2 x 8 (bit-identical to its XML's 8 x 50)
SOLVER="+env.overrides.solver_iterations=1 +env.overrides.ls_iterations=4"
case $ENV_NAME in ant|humanoid) VARIANT=${VARIANT:-attribution_steplimited} ;; esac
VARIANT=${VARIANT:-attribution}
case $ENV_NAME in
  swimmer) SOLVER="+env.overrides.solver_iterations=2 +env.overrides.ls_iterations=8" ;;&
  hopper) DEMOS=${DEMOS:-demos/hopper/sac100.npz}; EXPERT="expert.algo=sac expert.checkpoint=demos/hopper/expert_sac" ;;
  *) DEMOS=${DEMOS:-demos/$ENV_NAME/ppo100.npz}; EXPERT="expert.checkpoint=demos/$ENV_NAME/expert_ppo/policy" ;;
esac
if [ -z "${RESUME:-}" ] && [ ! -f $DEMOS ]; then
  t0=$SECONDS
  JAX_PLATFORMS=cpu python3 -m experiments.make_demos env=$ENV_NAME $EXPERT episodes=100 \
    ${DEMO_EXTRA:-} out=$DEMOS > $OUT/$JOB-demos.log 2>&1
  echo "demos: exit $? after $((SECONDS - t0)) s" | tee -a $OUT/$JOB-demos.log
fi
[ -f $DEMOS ] && echo "demos: $DEMOS $(sha256sum $DEMOS | cut -c1-16)"
LEFT=$(( ${DEADLINE:-$(( $(date +%s) + 560 ))} - $(date +%s) ))
T=$(( LEFT - 60 ))
if [ -d $R/checkpoints ] && [ -z "${FRESH:-}" ]; then  # a warm machine still holds the run
  args="resume=$R total_steps=$STEPS"
elif [ -n "${RESUME:-}" ]; then
  rm -rf $R; cp -r $RESUME $R
  args="resume=$R total_steps=$STEPS"
else
  args="env=$ENV_NAME variant=$VARIANT seed_list=$SEEDS total_steps=$STEPS
    epochs_per_chunk=10 lfd.demos=$DEMOS $SOLVER logging.progress=false logging.tensorboard=false
    logging.keep_checkpoints=1 logging.plot=false logging.run_dir=$R ${EXTRA:-}"
fi
echo "=== python3 -m experiments.run $args time_limit_s=$T" | tr -s ' \n' ' '; echo
t0=$SECONDS
timeout $((LEFT - 15)) python3 -m experiments.run $args time_limit_s=$T 2>&1 \
  | grep -v -i -e warp -e warn > $OUT/$JOB.log
echo "=== exit ${PIPESTATUS[0]} after $((SECONDS - t0)) s" | tee -a $OUT/$JOB.log
grep -e "first chunk" -e "final" -e "time limit" -e "rror" -e "epoch" $OUT/$JOB.log | tail -8
# the run directory less its checkpoint (small), then the checkpoint in 15 MiB parts when it
# fits what a call brings back (RESUME on a fresh machine needs it carried back in)
tar czf $OUT/$JOB.tgz -C /tmp/attr --exclude=checkpoints $JOB
tar czf /tmp/attr/$JOB-ckpt.tgz -C /tmp/attr $JOB/checkpoints
if [ $(stat -c %s /tmp/attr/$JOB-ckpt.tgz) -lt $((${CKPT_MAX_MIB:-45} << 20)) ]; then
  split -b 15M -d /tmp/attr/$JOB-ckpt.tgz $OUT/$JOB-ckpt.tgz.
fi
ls -la $OUT
