# Throughput on one GPU: bench/throughput.py (raw MJX stepping, Brax's ppo.train and our trainer
# at the same settings, LfD overhead, vmapped seeds, per-stage epoch timing) or, with PROFILE=1,
# bench/profile.py (device ms and kernels per trainer stage). Processes run one after another
# (side by side they would time-slice the GPU), each under its own time limit T; throughput.py
# rewrites its JSON after every finished workload, so a process cut by T keeps what it measured.
#
# With no arguments: one process from the variables below (environment, else the defaults). Each
# argument is one process instead: a list of VAR=value assignments over the environment's values.
#   variable   default             meaning
#   ENVS       ant                 --env; a comma list is one process (PROFILE=1: one per env)
#   PARTS      raw,brax,ours,lfd   --parts: raw,wrapped,brax,ours,lfd,seeds,stages
#   PRESET     brax                --preset: tiny, paper, massive, brax (Brax's published settings)
#   REPEATS    3                   --repeats: timed calls after one warm-up (median)
#   SEEDS      throughput.py's (5) --seeds: vmapped seeds of the seeds part
#   NUM_ENVS   the preset's        --num-envs (comma list: a sweep; PROFILE=1: one number)
#   LFD_RATIO  0.2                 --lfd-ratio: lfd.ratio of the lfd part / of the profile's LfD row
#   PRECISION  JAX's own           --matmul-precision: default, high, highest (the CLI's physics)
#   CMDBUF     0                   1: XLA command buffers (CUDA graphs) for while loops and
#                                  conditionals too (XLA_FLAGS=$CMDBUF_FLAGS below)
#   PROFILE    0                   1: bench/profile.py (traces in /tmp/prof; PARTS, REPEATS, SEEDS,
#                                  PRECISION unused)
#   T          300                 seconds per process (timeout; "exit 124" = cut)
#   NAME       <envs>_<parts>[_cmdbuf][_<precision>][_n<num_envs>]; PROFILE=1: profile_<env>...
#                                  stem of $OUT/<NAME>.json and .log (_2, _3, ... when taken)
#   EXTRA      none                more arguments to the python script, e.g. "--ppo KEY=VALUE"
# Results: $OUT/<NAME>.json (throughput.py: every number, device, versions, the exact command) and
# $OUT/<NAME>.log; the lines "=== <NAME> (limit T s): <command>" and "=== <NAME> exit <rc>".
#   usage: ENVS=humanoid PARTS=brax,ours,lfd REPEATS=2 T=250 bash bench/gpu/throughput.sh
#          REPEATS=2 bash bench/gpu/throughput.sh "ENVS=ant PARTS=brax,ours T=150" \
#            "ENVS=ant PARTS=ours CMDBUF=1 T=75" "ENVS=hopper PRESET=paper PARTS=ours,seeds T=240" \
#            "PROFILE=1 ENVS=ant,humanoid T=140"
#   PRELUDE=/dev/null ENVS=hopper PRESET=tiny PARTS=raw,ours bash bench/gpu/throughput.sh
#     (a CPU dry run with the venv)
# More examples: bench/gpu/README.md.
source ${PRELUDE:-bench/gpu/prelude.sh}
set -o pipefail
OUT=${OUT:-/tmp/throughput-out}; mkdir -p $OUT
CMDBUF_FLAGS="--xla_gpu_enable_command_buffer=FUSION,CUBLAS,CUBLASLT,CUSTOM_CALL,CUDNN,WHILE,CONDITIONAL"
KNOWN=" ENVS PARTS PRESET REPEATS SEEDS NUM_ENVS LFD_RATIO PRECISION CMDBUF PROFILE T NAME EXTRA XLA_FLAGS "
FAILED=0

free_name() {  # free_name STEM: STEM, or STEM_2, STEM_3, ... if $OUT has it
  local n=$1 i=2
  while [ -e $OUT/$n.log ] || [ -e $OUT/$n.json ]; do n=$1_$i; i=$((i + 1)); done
  echo $n
}

launch() {  # launch NAME SECONDS SCRIPT ARGS...: one process, its JSON and log in $OUT
  local name=$1 t=$2 script=$3 rc; shift 3
  echo "=== $name (limit ${t}s): ${XLA_FLAGS:+XLA_FLAGS=$XLA_FLAGS }python3 $script $*"
  timeout $t python3 $script "$@" --json $OUT/$name.json 2>&1 | grep -v -i warp \
    | tee $OUT/$name.log | grep -v -i -e warn -e '^\[bench\]' -e '^ *$'
  rc=${PIPESTATUS[0]}
  echo "=== $name exit $rc"
  [ $rc = 0 ] || FAILED=1
}

one() {  # one process (PROFILE=1: one per env) from the variables as they are now
  local envs=${ENVS:-ant} preset=${PRESET:-brax} t=${T:-300} suffix="" e
  [ "${CMDBUF:-0}" = 1 ] && { XLA_FLAGS="$CMDBUF_FLAGS${XLA_FLAGS:+ $XLA_FLAGS}"; suffix+=_cmdbuf; }
  [ -n "${XLA_FLAGS:-}" ] && export XLA_FLAGS
  [ -n "${PRECISION:-}" ] && suffix+=_$PRECISION
  [ -n "${NUM_ENVS:-}" ] && suffix+=_n${NUM_ENVS//,/_}
  if [ "${PROFILE:-0}" = 1 ]; then
    for e in ${envs//,/ }; do
      launch $(free_name ${NAME:+${NAME}_}profile_$e$suffix) $t bench/profile.py --env $e \
        --preset $preset ${NUM_ENVS:+--num-envs $NUM_ENVS} --lfd-ratio ${LFD_RATIO:-0.2} \
        --out /tmp/prof ${EXTRA:-}
    done
  else
    local parts=${PARTS:-raw,brax,ours,lfd}
    launch $(free_name ${NAME:-${envs//,/_}_${parts//,/_}$suffix}) $t bench/throughput.py \
      --env $envs --preset $preset ${NUM_ENVS:+--num-envs $NUM_ENVS} --repeats ${REPEATS:-3} \
      --parts $parts ${SEEDS:+--seeds $SEEDS} ${LFD_RATIO:+--lfd-ratio $LFD_RATIO} \
      ${PRECISION:+--matmul-precision $PRECISION} ${EXTRA:-}
  fi
}

check() {  # check SPEC: SPEC assigns only the variables above
  local before= v
  before=$(compgen -v)
  eval "$1" || return 1
  for v in $(comm -13 <(echo "$before" | sort) <(compgen -v | sort)); do
    [[ $KNOWN == *" $v "* ]] || { echo "unknown variable $v in \"$1\" (known:$KNOWN)"; return 1; }
  done
}

[ $# = 0 ] && set -- ""
for spec in "$@"; do ( check "$spec" ) || exit 2; done  # all checked before any runs
for spec in "$@"; do ( eval "$spec"; one; exit $FAILED ) || FAILED=1; done
exit $FAILED
