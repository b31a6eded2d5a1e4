# Several attribution grids (bench/gpu/attribution.sh) at once on one GPU, one process per body:
# each paper-preset program is bound by its sequence of small kernels, not by the GPU's width,
# so programs side by side share the card, though not evenly (H100: ant's 255 runs ~3 s per
# epoch beside swimmer's 225 at 20-25 s). $OUT/<env>.tgz (15 MiB parts when larger: cat them)
# holds that body's run directory less its checkpoint, and its logs; the checkpoints stay in
# /tmp/attr, where the next call on the warm machine continues them.
#   usage: DEADLINE=$(( $(date +%s) + 560 )) ENVS="ant humanoid swimmer" bash bench/gpu/attribution_many.sh
#   per-body steps: STEPS_ant=... (default 3 M for ant and humanoid, 1 M otherwise); any other
#   attribution.sh setting per body likewise: VARIANT_ant, SEEDS_ant, DEMOS_ant, DEMO_EXTRA_ant, JOB_ant, CKPT_MAX_MIB_ant
source ${PRELUDE:-bench/gpu/prelude.sh}
FINAL_OUT=${OUT:-/tmp/attribution-out}; STAGE=/tmp/attr-stage
export PRELUDE=/dev/null DEADLINE=${DEADLINE:-$(( $(date +%s) + 560 ))} OUT=$STAGE CKPT_MAX_MIB=0
mkdir -p $FINAL_OUT $STAGE
for e in ${ENVS:-ant humanoid swimmer}; do
  case $e in ant|humanoid) s=3000000 ;; *) s=1000000 ;; esac
  (for v in VARIANT SEEDS DEMOS DEMO_EXTRA JOB CKPT_MAX_MIB; do var=${v}_$e; [ -n "${!var:-}" ] && export $v="${!var}"; done
   var=STEPS_$e
   ENV_NAME=$e STEPS=${!var:-$s} exec bash bench/gpu/attribution.sh) > $STAGE/$e-attribution.sh.log 2>&1 &
done
wait
for e in ${ENVS:-ant humanoid swimmer}; do
  tail -n 6 $STAGE/$e-attribution.sh.log
  tar czf $FINAL_OUT/$e.tgz -C $STAGE $(cd $STAGE && ls -d $e-*)
  if [ $(stat -c %s $FINAL_OUT/$e.tgz) -gt $((15 << 20)) ]; then  # a file back is at most 16 MiB
    split -b 15M -d $FINAL_OUT/$e.tgz $FINAL_OUT/$e.tgz. && rm $FINAL_OUT/$e.tgz
  fi
done
ls -la $FINAL_OUT
