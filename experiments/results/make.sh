#!/usr/bin/env bash
# Regenerates every table and figure in experiments/results/ from the committed per-epoch CSVs
# (RESULTS.md gives the training commands that produced them). From the repository root:
#   bash experiments/results/make.sh
#   bash experiments/results/make.sh pack RUN_DIR DEST   # copy a run's config + gzipped CSV here
set -euo pipefail
cd "$(dirname "$0")/../.."
R=experiments/results
if [ "${1:-}" = pack ]; then  # config.yaml, train_config.json, summary.json, metrics.csv.gz
  mkdir -p "$3"
  cp "$2"/config.yaml "$2"/train_config.json "$2"/summary.json "$3"/
  [ -f "$2"/metrics.csv ] && gzip -9nc "$2"/metrics.csv > "$3"/metrics.csv.gz
  exit 0
fi
report() { python -m experiments.report "$@" > /dev/null; echo "wrote ${*: -1}"; }
# Table 1 / Fig. 3, paper preset (hopper, swimmer; CPU)
report $R/table1/runs --out $R/table1
report $R/table1/runs --metric eval --out $R/table1/eval  # deterministic evaluation return
# hopper and swimmer on fresh seeds 100-104, alone and pooled with seeds 0-4
report $R/fresh-seeds/runs --out $R/fresh-seeds
report $R/table1/runs $R/fresh-seeds/runs --out $R/fresh-seeds/pooled-10-seeds
# Brax-scale row (ant, humanoid; massive preset, H100)
report $R/brax/runs --out $R/brax
# Fig. 6: ratios 0.2 and 0.4 with guidance for the whole run, beside the PPO and DemoPPO runs
# above. hopper: paper preset (CPU); ant: massive preset (H200), up to the 0.4 run's stop at 27.9 M
report $R/fig6/runs $R/table1/runs/hopper-paper --env hopper --out $R/fig6/hopper
report $R/fig6/brax-runs $R/brax/runs/ant-massive --env ant --max-steps 27852800 --out $R/fig6/ant-brax
