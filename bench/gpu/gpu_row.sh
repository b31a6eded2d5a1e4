# A Table-1 row on the GPU itself: hopper, paper preset, PPO and the calibrated DemoPPO (ratio
# 0.4) x 5 seeds from SEED as one vmapped program, 1 M steps each, with the fixed MJX solver
# budget (1 iteration x 4 line-search steps: the returns are RESULTS.md's "fixed solver budget"
# row). The command is RESULTS.md's for that row, on the GPU. The demonstrations are carried
# (demos/hopper/sac100.npz: make_demos env=hopper expert.algo=sac
# expert.checkpoint=demos/hopper/expert_sac episodes=100) or, when absent, recorded first on the
# host CPU. The run stops before DEADLINE (time_limit_s, at a chunk boundary); $OUT/$JOB.tgz holds
# the run directory with its newest checkpoint, so the next call continues with RESUME=<its
# unpacked run directory>.
#   usage: DEADLINE=$(( $(date +%s) + 560 )) bash bench/gpu/gpu_row.sh
#          DEADLINE=... RESUME=runs/gpu-row/hopper-gpu-row bash bench/gpu/gpu_row.sh
#   PRELUDE=/dev/null DEADLINE=$(( $(date +%s) + 200 )) STEPS=8000 bash bench/gpu/gpu_row.sh
source ${PRELUDE:-bench/gpu/prelude.sh}
OUT=${OUT:-/tmp/gpu-row-out}; JOB=${JOB:-hopper-gpu-row}; STEPS=${STEPS:-1000000}
R=/tmp/gr/$JOB; mkdir -p $OUT /tmp/gr
DEMOS=demos/hopper/sac100.npz
if [ ! -f $DEMOS ]; then
  t0=$SECONDS
  JAX_PLATFORMS=cpu python3 -m experiments.make_demos env=hopper expert.algo=sac \
    expert.checkpoint=demos/hopper/expert_sac episodes=100 out=$DEMOS > $OUT/demos.log 2>&1
  echo "demos: exit $? after $((SECONDS - t0)) s" | tee -a $OUT/demos.log
fi
echo "demos: $(sha256sum $DEMOS | cut -c1-16)"
# time_limit_s counts from the training loop's start and is checked after each chunk, so the
# run ends up to ~20 s (imports, env build) + one chunk (~20 s on an H100) after T: T leaves
# 60 s, and the SIGTERM at DEADLINE - 15 (checkpointed at the chunk's end) is the fallback
LEFT=$(( ${DEADLINE:-$(( $(date +%s) + 560 ))} - $(date +%s) ))
T=$(( LEFT - 60 ))
if [ -n "${RESUME:-}" ]; then
  rm -rf $R; cp -r $RESUME $R
  args="resume=$R total_steps=$STEPS"
else
  args="env=hopper seeds=5 seed=${SEED:-100} lfd_sweep=[0,0.4] total_steps=$STEPS
    epochs_per_chunk=10 lfd.demos=$DEMOS +env.overrides.solver_iterations=1
    +env.overrides.ls_iterations=4 logging.progress=false logging.tensorboard=false
    logging.keep_checkpoints=1 logging.run_dir=$R ${EXTRA:-}"
fi
echo "=== python3 -m experiments.run $args time_limit_s=$T" | tr -s ' \n' ' '; echo
t0=$SECONDS
timeout $((LEFT - 15)) python3 -m experiments.run $args time_limit_s=$T 2>&1 \
  | grep -v -i -e warp -e warn > $OUT/$JOB.log
echo "=== exit ${PIPESTATUS[0]} after $((SECONDS - t0)) s" | tee -a $OUT/$JOB.log
grep -e "first chunk" -e "final" -e "time limit" -e "rror" $OUT/$JOB.log | tail -6
tar czf $OUT/$JOB.tgz -C /tmp/gr $JOB
ls -la $OUT
