# Issue-8 throughput table on one GPU in two device calls, each well inside the 10-min limit:
#   STAGE=1: ant at Brax's settings (raw / Brax ppo.train / ours / ours+LfD) + hopper paper 5 seeds vs 1
#   STAGE=2: humanoid at Brax's settings (same parts) + inmoov/jaka raw and training at 1024/4096 envs
#   STAGE=3: ant LfD on/off + per-stage epoch timing, then hopper paper 5 seeds vs 1 (long compiles)
#   STAGE=4: humanoid LfD on/off + per-stage timing, then inmoov/jaka raw and training at 4096 envs
#   STAGE=5: ant and humanoid raw / Brax / ours under matmul precision 'highest' (the CLI's, and
#            MuJoCo Playground's advice for MJX); stages 1-4 run at JAX's default precision
#   STAGE=6: ant Brax / ours / ours+LfD (after the fused LfD pass and KL-stop removal) + hopper seeds
#   STAGE=7: humanoid Brax / ours / ours+LfD + inmoov/jaka raw and training at 4096 envs
#   STAGE=8: hopper 5 seeds vs 1 first (long compiles), then ant Brax / ours with the default
#            XLA flags and with command buffers (CUDA graphs) for while loops too, in separate
#            processes (launch overhead: 128 SGD steps and 80 env steps per epoch are loops)
#   STAGE=9: bench/profile.py on ant and humanoid (device ms and kernels per trainer stage), then
#            humanoid Brax / ours / ours+LfD
#   STAGE=10: ant Brax / ours / ours with command buffers for loops, then humanoid Brax / ours /
#             ours+LfD (docs/perf-notes.md: a flat Adam here gave no gain)
#   STAGE=11: hopper paper 5 seeds vs 1, then bench/profile.py on ant and humanoid
# Each part has its own time limit; throughput.py rewrites its JSON after every finished workload.
source bench/gpu/prelude.sh
set -o pipefail
CMDBUF_WHILE="--xla_gpu_enable_command_buffer=FUSION,CUBLAS,CUBLASLT,CUSTOM_CALL,CUDNN,WHILE,CONDITIONAL"
part() {  # part NAME SECONDS throughput.py-args...
  local name=$1 t=$2; shift 2
  echo "=== $name (limit ${t}s): $*"
  timeout $t python3 bench/throughput.py "$@" --json $OUT/$name.json 2>&1 | grep -v -i warp \
    | tee $OUT/$name.log | grep -v -e '^\[bench\]' -e '^ *$'
  echo "=== $name exit $?"
}
robots_4096() {  # robots_4096 DEFAULT_SECONDS: inmoov/jaka raw and training at 4096 envs
  part robots_4096 ${T_ROB:-$1} --env inmoov,jaka --num-envs 4096 --preset massive --repeats 2 \
    --parts raw,ours
}
if [ "${STAGE:-1}" = 1 ]; then
  part ant ${T_ANT:-330} --env ant --preset brax --repeats 3 --parts raw,brax,ours,lfd
  part hopper_seeds ${T_HOP:-180} --env hopper --preset paper --repeats 3 --parts ours,seeds --seeds 5
elif [ "$STAGE" = 3 ]; then
  part ant_stages ${T_ANT:-230} --env ant --preset brax --repeats 3 --parts ours,lfd,stages
  part hopper_seeds ${T_HOP:-320} --env hopper --preset paper --repeats 2 --parts ours,seeds --seeds 5
elif [ "$STAGE" = 4 ]; then
  part humanoid_stages ${T_HUM:-300} --env humanoid --preset brax --repeats 3 --parts ours,lfd,stages
  robots_4096 250
elif [ "$STAGE" = 6 ]; then
  part ant_vs_brax ${T_ANT:-280} --env ant --preset brax --repeats 2 --parts brax,ours,lfd
  part hopper_seeds ${T_HOP:-250} --env hopper --preset paper --repeats 2 --parts ours,seeds --seeds 5
elif [ "$STAGE" = 7 ]; then
  part humanoid_vs_brax ${T_HUM:-320} --env humanoid --preset brax --repeats 2 --parts brax,ours,lfd
  robots_4096 200
elif [ "$STAGE" = 8 ]; then
  part hopper_seeds ${T_HOP:-240} --env hopper --preset paper --repeats 2 --parts ours,seeds --seeds 5
  part ant_default ${T_ANT:-140} --env ant --preset brax --repeats 2 --parts brax,ours
  XLA_FLAGS="$CMDBUF_WHILE" part ant_cmdbuf_while ${T_ANT:-140} --env ant --preset brax --repeats 2 \
    --parts brax,ours
elif [ "$STAGE" = 10 ]; then
  part ant_vs_brax ${T_ANT:-150} --env ant --preset brax --repeats 2 --parts brax,ours
  XLA_FLAGS="$CMDBUF_WHILE" part ant_cmdbuf_while ${T_OURS:-75} --env ant --preset brax \
    --repeats 2 --parts ours
  part humanoid_vs_brax ${T_HUM:-250} --env humanoid --preset brax --repeats 2 --parts brax,ours,lfd
elif [ "$STAGE" = 11 ]; then
  part hopper_seeds ${T_HOP:-240} --env hopper --preset paper --repeats 2 --parts ours,seeds --seeds 5
  for e in ant humanoid; do
    timeout ${T_PROF:-140} python3 bench/profile.py --env $e --preset brax --lfd-ratio 0.2 \
      --out /tmp/prof --json $OUT/profile_$e.json 2>&1 | grep -v -i -e warp -e warn
  done
elif [ "$STAGE" = 9 ]; then
  for e in ant humanoid; do
    timeout ${T_PROF:-150} python3 bench/profile.py --env $e --preset brax --lfd-ratio 0.2 \
      --out /tmp/prof --json $OUT/profile_$e.json 2>&1 | grep -v -i -e warp -e warn
  done
  part humanoid_vs_brax ${T_HUM:-270} --env humanoid --preset brax --repeats 2 --parts brax,ours,lfd
elif [ "$STAGE" = 5 ]; then
  part ant_highest ${T_ANT:-250} --env ant --preset brax --repeats 3 --parts raw,brax,ours \
    --matmul-precision highest
  part humanoid_highest ${T_HUM:-300} --env humanoid --preset brax --repeats 3 \
    --parts raw,brax,ours --matmul-precision highest
else
  part humanoid ${T_HUM:-380} --env humanoid --preset brax --repeats 3 --parts raw,brax,ours,lfd
  part robots ${T_ROB:-170} --env inmoov,jaka --num-envs 1024,4096 --preset massive --repeats 2 \
    --parts raw,ours
fi
