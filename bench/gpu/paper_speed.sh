# Paper-preset speed on one GPU machine (bench/paper_speed.py): Brax's solver budget vs a fixed
# one, XLA command buffers (CUDA graphs) with WHILE/CONDITIONAL nodes, humanoid, and the host's
# CPU. One process per variant, one after another (processes side by side time-slice the GPU).
#   usage: bash bench/gpu/paper_speed.sh            # ~8 minutes; rows in $OUT/paper_speed.json
#          QUICK=1 bash bench/gpu/paper_speed.sh    # ~5 minutes: the first five variants
source ${PRELUDE:-bench/gpu/prelude.sh}
OUT=${OUT:-/tmp/paper-speed}; mkdir -p $OUT
J=$OUT/paper_speed.json
FAST="--env-override solver_iterations=1 --env-override ls_iterations=4"
CB="--xla_gpu_enable_command_buffer=FUSION,CUBLAS,CUBLASLT,CUSTOM_CALL,CUDNN,WHILE,CONDITIONAL"
ps() { timeout ${PS_T:-150} python3 bench/paper_speed.py --repeats 2 --json $J "$@" 2>&1 \
  | grep -v -i -e warp -e warn | tee -a $OUT/paper_speed.log; }
ps --env hopper --runs 10 --label "solver 4 it. x 50 ls (Brax)"
ps --env hopper --runs 10,50 $FAST --label "solver 1 it. x 4 ls"
XLA_FLAGS=$CB ps --env hopper --runs 10 $FAST --label "1 x 4 + command buffers"
ps --env humanoid --runs 10 --label "solver 1 x 4 (Brax)"
JAX_PLATFORMS=cpu ps --env hopper --runs 1 $FAST --label "host CPU, 1 x 4"
[ -n "${QUICK:-}" ] && exit 0
XLA_FLAGS=$CB ps --env hopper --runs 10 --label "4 x 50 + command buffers"
XLA_FLAGS=$CB ps --env humanoid --runs 10 --label "1 x 4 + command buffers"
JAX_PLATFORMS=cpu ps --env humanoid --runs 1 --label "host CPU"
