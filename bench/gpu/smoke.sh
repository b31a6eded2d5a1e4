# GPU smoke on the image's own CUDA JAX (0.11.x; the CPU suite runs on 0.10.x): README's GPU
# command for a short time (its time to the first chunk, compile included), the same run resumed
# from its stored executables (its second start: no trace, no compile), the quickstart's run
# (PPO and DemoPPO on hopper with the shipped demonstrations), then the algorithm tests on the GPU
# (pytest carried in .whl: ../shared/device/fetch-wheels.sh pytest pluggy iniconfig pygments
# packaging pytest-xdist execnet pytest-timeout; without xdist the tests run in one process).
#   usage: bash bench/gpu/smoke.sh            # ~5 minutes; $OUT/smoke.log, $OUT/smoke-*.json
#          RUNS=0 PT=300 bash bench/gpu/smoke.sh   # the tests only
#          PRELUDE=/dev/null ST=120 bash bench/gpu/smoke.sh   (a CPU dry run with the venv)
source ${PRELUDE:-bench/gpu/prelude.sh}
OUT=${OUT:-/tmp/smoke-out}; S=/tmp/smoke; rm -rf $S; mkdir -p $OUT $S
LOG=$OUT/smoke.log
Q="logging.progress=false logging.tensorboard=false compilation_cache_dir=$S/xla"
run() {  # run NAME ARGS...: one CLI run, its exit code, first-chunk time and final line
  local name=$1 t0=$SECONDS; shift
  timeout ${ST:-170} python3 -m experiments.run "$@" > $S/$name.log 2>&1
  local rc=$?
  echo "=== $name: exit $rc after $((SECONDS - t0)) s: $*" | tee -a $LOG
  grep -e "first chunk" -e "final eval" -e "Error" -e "error:" $S/$name.log | tail -4 | tee -a $LOG
  [ -f $S/$name/summary.json ] && cp $S/$name/summary.json $OUT/smoke-$name.json
}
if [ "${RUNS:-1}" = 1 ]; then  # RUNS=0: the tests only
run ant env=ant preset=massive total_steps=50000000 time_limit_s=60 num_eval_envs=16 \
  logging.run_dir=$S/ant $Q $ANT
run ant-resumed resume=$S/ant time_limit_s=20 $Q
run quickstart 'lfd_sweep=[0,0.4]' total_steps=8000 logging.run_dir=$S/quickstart $Q
fi
t0=$SECONDS
# pyproject's addopts spread the tests over xdist workers; without xdist, one process
python3 -c "import xdist" 2> /dev/null && XD="" || XD="-o addopts=-ra"
timeout ${PT:-200} python3 -m pytest -q -p no:cacheprovider $XD --tb=short tests/test_losses.py \
  tests/test_gae.py tests/test_kmeans.py tests/test_lfd.py tests/test_guidance.py \
  tests/test_config_defaults.py tests/test_train_probe.py tests/test_executables.py 2>&1 \
  | grep -v -i -e warp -e "warn" > $OUT/pytest.log
RC=${PIPESTATUS[0]}
grep -e "^FAILED" -e "^ERROR" -e " passed" -e " failed" $OUT/pytest.log | tee -a $LOG
echo "=== pytest: exit $RC after $((SECONDS - t0)) s" | tee -a $LOG
