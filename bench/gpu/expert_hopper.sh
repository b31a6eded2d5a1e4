# Hopper PPO expert (massive preset) + demonstrations, on one GPU. Outputs in $OUT.
#   usage: [STEPS=30000000] bash bench/gpu/expert_hopper.sh   (no time limit: see expert_hopper_short.sh)
source bench/gpu/prelude.sh
set -o pipefail
STEPS=${STEPS:-30000000}
time python3 -m experiments.make_demos env=hopper expert.total_steps=$STEPS \
  'expert.ppo_overrides=["epochs_per_chunk=10","logging.progress=false","num_eval_envs=16"]' \
  out=demos/hopper/expert100.npz 2>&1 | grep -v -i warp | tee $OUT/hopper_expert.log
time python3 -m experiments.make_demos env=hopper expert.checkpoint=demos/hopper/expert_ppo \
  episodes=40 out=demos/hopper/expert.npz 2>&1 | grep -v -i warp | tail -5 | tee -a $OUT/hopper_expert.log
cp demos/hopper/expert100.npz demos/hopper/expert.npz $OUT/
cp demos/hopper/expert_ppo/metrics.csv $OUT/hopper_expert_metrics.csv
cp demos/hopper/expert_ppo/learning_curve.png $OUT/hopper_expert_curve.png
cp demos/hopper/expert_ppo/train_config.json $OUT/hopper_expert_config.json
