# Paper-preset runs on the device host's CPU cores, one process per run (seed x lfd.ratio).
# At 4 envs per run a run's wall-clock is one MJX step's latency times 250 k steps per 1 M, so
# a wide device gains nothing unless many runs share a program, while a vmapped program spreads
# poorly over CPU cores: separate processes use all 16.
# Demonstrations are recorded first, on the CPU (deterministic, so a resumed call records the
# same file: its sha256 is printed each call). Each run stops at T s (time_limit_s, a checkpoint
# at a chunk boundary); $OUT/$JOB.tgz holds every run directory with its newest checkpoint, so the
# next call continues with RESUME=<the unpacked folder>.
# CORES (e.g. "0-9"): run i pinned to the i-th core of the list (taskset), beside a GPU job;
# DEADLINE (epoch seconds): T is then what is left after the demonstrations, less 60 s.
#   usage: T=480 JOB=humanoid bash bench/gpu/cpu_runs.sh
#          T=480 JOB=humanoid RESUME=runs/gpu-callN/humanoid bash bench/gpu/cpu_runs.sh
#   PRELUDE=/dev/null T=40 EPISODES=2 SEEDS=100 STEPS=8000 EXTRA="ppo.unroll_length=100" \
#     bash bench/gpu/cpu_runs.sh                                  # a dry run with the venv
source ${PRELUDE:-bench/gpu/prelude.sh}
export JAX_PLATFORMS=cpu
T=${T:-480}
ENV_NAME=${ENV_NAME:-humanoid}
JOB=${JOB:-$ENV_NAME}
SEEDS=${SEEDS:-100 101 102 103 104}
RATIOS=${RATIOS:-0 0.4}
STEPS=${STEPS:-3000000}
OUT=${OUT:-/tmp/cpu-runs-out}
D=/tmp/cr/$JOB; mkdir -p $OUT $D
echo "host: $(nproc) cores, $(lscpu | grep -m1 "Model name" | sed "s/.*: *//")"
t0=$SECONDS
EXPERT=${EXPERT:-expert.checkpoint=demos/$ENV_NAME/expert_ppo/policy}  # make_demos' expert arguments
timeout 300 python3 -m experiments.make_demos env=$ENV_NAME $EXPERT \
  episodes=${EPISODES:-100} out=$D/demos.npz > $D/demos.log 2>&1
echo "demos: exit $? after $((SECONDS - t0)) s; $(sha256sum $D/demos.npz | cut -c1-16)" | tee -a $D/demos.log
[ -n "${DEADLINE:-}" ] && T=$((DEADLINE - $(date +%s) - 60))
cores=($(python3 -c "import sys; print(*[c for p in sys.argv[1].split(',') if p for c in
  (range(int(p.split('-')[0]), int(p.split('-')[-1]) + 1))])" "${CORES:-}"))
COMMON="preset=paper total_steps=$STEPS epochs_per_chunk=10 logging.progress=false
  logging.tensorboard=false logging.keep_checkpoints=1 logging.plot=false"
names=()
for s in $SEEDS; do for r in $RATIOS; do
  n=r$r-s$s; names+=($n)
  if [ -n "${RESUME:-}" ] && [ -d "$RESUME/$n" ]; then
    rm -rf $D/$n; cp -r $RESUME/$n $D/$n
    args="resume=$D/$n total_steps=$STEPS time_limit_s=$T"
  else
    demos=""; [ "$r" != 0 ] && demos="lfd.demos=$D/demos.npz"
    args="env=$ENV_NAME seed=$s lfd.ratio=$r $demos $COMMON $EXTRA time_limit_s=$T logging.run_dir=$D/$n"
  fi
  pin=""; [ ${#cores[@]} -gt 0 ] && pin="taskset -c ${cores[$(( ${#names[@]} - 1 ))]}"
  (timeout $((T + 240)) $pin python3 -m experiments.run $args > $D/$n.log 2>&1
   echo "[$n] exit $? after $((SECONDS - t0)) s" >> $D/$n.log) &
done; done
wait
for n in "${names[@]}"; do echo "=== $n"; grep -v -i -e warp -e warn -e "^ *$" $D/$n.log | tail -3; done
tar czf $OUT/$JOB.tgz --exclude=demos.npz -C /tmp/cr $JOB
ls -la $OUT
