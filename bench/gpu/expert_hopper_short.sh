# The hopper PPO expert inside a time budget: train for at most T1 s, then record 40 episodes
# from its newest checkpoint (whatever it reached). Outputs in $OUT.
#   usage: [T1=150 STEPS=20000000] bash bench/gpu/expert_hopper_short.sh
source bench/gpu/prelude.sh
T1=${T1:-150}
timeout $T1 python3 -m experiments.make_demos env=hopper expert.total_steps=${STEPS:-20000000} \
  'expert.ppo_overrides=["epochs_per_chunk=5","logging.progress=false","num_eval_envs=8"]' \
  episodes=40 out=demos/hopper/expert.npz 2>&1 | grep -v -i warp | tail -25 > $OUT/hopper_expert.log
ls demos/hopper/expert.npz 2>/dev/null || timeout 70 python3 -m experiments.make_demos env=hopper \
  expert.checkpoint=demos/hopper/expert_ppo episodes=40 out=demos/hopper/expert.npz 2>&1 \
  | grep -v -i warp | tail -25 >> $OUT/hopper_expert.log
cp demos/hopper/expert.npz $OUT/ 2>/dev/null
cp demos/hopper/expert_ppo/metrics.csv $OUT/hopper_expert_metrics.csv 2>/dev/null
cp demos/hopper/expert_ppo/train_config.json $OUT/hopper_expert_config.json 2>/dev/null
tail -5 $OUT/hopper_expert.log
