# Calibration sweeps (experiments/results/calibration/): DemoPPO settings swept as ONE vmapped
# program per env, beside PPO on the same seeds, all jobs at once on one GPU (each is bound by
# one MJX step's latency at the paper preset's 4 envs per run, so they share the card well).
# Each job trains for T seconds of wall clock (time_limit_s: a checkpointed stop at a chunk
# boundary, every run of a job at the same epoch) and packs metrics.csv, config.yaml,
# train_config.json, summary.json and its log into $OUT/<job>.tgz (no checkpoints: jobs are
# sized to finish inside one call).
#   usage: T=420 SEED=0 JOBS="hopper-grid hopper-ppo" bash bench/gpu/calibrate.sh
#   jobs: hopper-grid, swimmer-grid (stage 1), hopper-stage2, swimmer-stage2 (stage 2; STOP=8:
#   the short guidance's lfd.stop_epoch), hopper-chosen, swimmer-chosen (CHOSEN="lfd.* ..."),
#   hopper-ppo, swimmer-ppo; default JOBS="hopper-grid hopper-ppo swimmer-grid swimmer-ppo"
#   PRELUDE=/dev/null T=30 EXTRA="ppo.num_envs=2 ppo.unroll_length=16 ppo.update_epochs=2" \
#     JOBS=hopper-grid bash bench/gpu/calibrate.sh        # a CPU dry run with the venv
# Demonstrations: demos/hopper/sac100.npz, demos/swimmer/ppo100.npz (experiments/results/RESULTS.md).
source ${PRELUDE:-bench/gpu/prelude.sh}
T=${T:-420}
SEED=${SEED:-0}
JOBS=${JOBS:-hopper-grid hopper-ppo swimmer-grid swimmer-ppo}
OUT=${OUT:-/tmp/calib-out}; mkdir -p $OUT /tmp/c
COMMON="preset=paper seeds=5 seed=$SEED total_steps=10000000000 num_eval_envs=0 epochs_per_chunk=2
  logging.progress=false logging.tensorboard=false logging.checkpoint_every=1000000
  logging.plot=false"
# stage 1: the form of the D_p term x its weight x its advantage, guided for the whole run
GRID="lfd.ratio=0.2 lfd.threshold=0.9 lfd.stop_epoch=1000000 sweep.lfd.term=[unclipped,clipped,separate]
  sweep.lfd.coef=[0.1,1] sweep.lfd.advantage=[td,td_positive,constant]"
# stage 2 (stage 1's best form: separate D_p steps, constant advantage): how many frames, which
# ones, and for how long, with PPO in the same program (ratio 0: its LfD settings are inert, and
# the report keeps one copy of each PPO seed). Several jobs in one call time-slice the GPU
# (stage 1 ran 4 jobs at ~40 s per epoch each), so stage 2 is one job per env and call.
STAGE2="lfd.term=separate lfd.advantage=constant sweep.lfd.ratio=[0,0.1,0.2,0.4]
  sweep.lfd.threshold=[0.5,0.9,1.0] sweep.lfd.stop_epoch=[${STOP:-8},1000000]"
declare -A ARGS=(
  [hopper-grid]="env=hopper lfd.demos=demos/hopper/sac100.npz $GRID"
  [hopper-ppo]="env=hopper lfd.ratio=0"
  [swimmer-grid]="env=swimmer lfd.demos=demos/swimmer/ppo100.npz $GRID"
  [swimmer-ppo]="env=swimmer lfd.ratio=0"
)
ARGS[hopper-stage2]="env=hopper lfd.demos=demos/hopper/sac100.npz $STAGE2"
ARGS[swimmer-stage2]="env=swimmer lfd.demos=demos/swimmer/ppo100.npz $STAGE2"
ARGS[hopper-chosen]="env=hopper lfd.demos=demos/hopper/sac100.npz ${CHOSEN:-}"
ARGS[swimmer-chosen]="env=swimmer lfd.demos=demos/swimmer/ppo100.npz ${CHOSEN:-}"
one() {
  local j=$1 d=/tmp/c/$1 t0=$SECONDS
  timeout $((T + 150)) python3 -m experiments.run $COMMON ${ARGS[$j]} $EXTRA time_limit_s=$T \
    logging.run_dir=$d > /tmp/c/$j.log 2>&1
  echo "[$j] exit $? after $((SECONDS - t0)) s" >> /tmp/c/$j.log
  tar czf $OUT/$j.tgz -C /tmp/c $j.log $(cd /tmp/c && ls -d $j/metrics.csv $j/config.yaml \
    $j/train_config.json $j/summary.json 2>/dev/null)
}
for j in $JOBS; do one $j & done
wait
for j in $JOBS; do echo "=== $j"; grep -v -i -e warp -e warn -e "^ *$" /tmp/c/$j.log | tail -4; done
