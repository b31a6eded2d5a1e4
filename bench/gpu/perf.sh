# Issue-8 throughput table on one GPU: ENVS (default ant), Brax's published settings.
# usage: ENVS=humanoid PARTS=raw,brax,ours,lfd bash bench/gpu/perf.sh
source bench/gpu/prelude.sh
set -o pipefail
ENVS=${ENVS:-ant}
PARTS=${PARTS:-raw,brax,ours,lfd}
python3 bench/throughput.py --env $ENVS --preset ${PRESET:-brax} --repeats ${REPEATS:-3} \
  --parts $PARTS ${EXTRA:-} --json $OUT/perf_${ENVS//,/_}.json 2>&1 | grep -v -i warp | tee $OUT/perf_${ENVS//,/_}.log
