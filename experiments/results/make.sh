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
# Calibration (GPU, seeds 0-4): stage 1 = D_p form x coef x advantage, compared over the
# common steps of the grid and its PPO (time-limited jobs stopped at different epochs);
# stage 2 = ratio x threshold x stop_epoch of stage 1's best form, PPO inside the grid
C=$R/calibration
report $C/stage1/runs/hopper-grid $C/stage1/runs/hopper-ppo --max-steps 32000 --out $C/stage1/hopper
report $C/stage1/runs/swimmer-grid $C/stage1/runs/swimmer-ppo --max-steps 40000 --out $C/stage1/swimmer
report $C/stage2/runs/hopper-stage2 --out $C/stage2/hopper
report $C/stage2/runs/swimmer-stage2 --out $C/stage2/swimmer
# the chosen setting on fresh seeds 100-104 (2-core CPU; hopper, swimmer 1 M steps beside PPO
# and eq. 5 as written (lfd=paper) on the same seeds; ant and humanoid 3 M steps beside PPO)
report $C/fresh-seeds/runs $R/fresh-seeds/runs --out $C/fresh-seeds
report $C/fresh-seeds/runs $R/fresh-seeds/runs --metric eval --out $C/fresh-seeds/eval
# when to stop the calibrated guidance over 1 M steps (choosing seeds 0-4; 2-core CPU): stop_epoch
# {62, 125, never} beside Table 1's PPO and eq. 5 runs of the same seeds
report $C/stop/runs/swimmer-stop-s0 $R/table1/runs/swimmer-paper --out $C/stop/swimmer
report $C/stop/runs/swimmer-stop-s0 $R/table1/runs/swimmer-paper --metric eval --out $C/stop/swimmer/eval
report $C/stop/runs/hopper-stop-s0 $R/table1/runs/hopper-paper --out $C/stop/hopper
report $C/stop/runs/hopper-stop-s0 $R/table1/runs/hopper-paper --metric eval --out $C/stop/hopper/eval
# the stop at half the run (stop_epoch 125) on the fresh seeds 100-104, beside the fresh-seed runs
# guided throughout, PPO and eq. 5 as written
F="$C/stop/runs/hopper-stop125-s100 $C/stop/runs/swimmer-stop125-s100 $C/fresh-seeds/runs/hopper-chosen-s100
  $C/fresh-seeds/runs/swimmer-chosen-s100 $R/fresh-seeds/runs"
report $F --out $C/stop/fresh-seeds
report $F --metric eval --out $C/stop/fresh-seeds/eval
# Fig. 5, InMoov: PPO vs calibrated DemoPPO, seeds 100-104, demonstrations from a PPO expert (CPU)
report $R/fig5/runs --out $R/fig5/inmoov
report $R/fig5/runs --metric eval --out $R/fig5/inmoov/eval
# hopper with a fixed MJX solver budget (1 iteration x 4 line-search steps, Brax's ant/humanoid
# setting) on fresh seeds 100-104: PPO and calibrated DemoPPO (2-core CPU)
report $R/solver-budget/runs --out $R/solver-budget
# the same 10 runs on the 16 CPU cores of a GPU machine's host, one process per core (jax 0.11.2)
report $R/solver-budget/host16-runs --out $R/solver-budget/host16
# the same 10 runs as one vmapped program on a GPU (epochs 1-160 on an H100, 161-250 resumed on
# an H200; bench/gpu/gpu_row.sh)
report $R/solver-budget/gpu-runs --out $R/solver-budget/gpu
# guidance methods (seeds 100-104; 2-core CPU): hopper (same solver budget, 1 M steps), the
# solver-budget PPO and calibrated DemoPPO beside DAPG (alone and after BC), BC init and PPO + BC;
# ant (3 M steps), the fresh-seed PPO and calibrated DemoPPO beside DAPG (alone, after BC), BC init
# and PPO + BC
report $R/solver-budget/runs $R/baselines/runs $C/fresh-seeds/runs/ant-chosen-s100 --out $R/baselines
# Fig. 5, JAKA, seeds 1-2 (H100): PPO and calibrated DemoPPO in one program, the CPU runs'
# settings; the evaluation return (2000-step episodes end together, every ~16 epochs)
report $R/jaka/gpu-s1-2 --metric eval --out $R/jaka/fig5-gpu
report $R/jaka/gpu-s1-2 --metric env/pressed --out $R/jaka/fig5-gpu/pressed  # share of steps pressed
report $R/jaka/gpu-s1-2 --metric env/touching --out $R/jaka/fig5-gpu/touching
# Fig. 5, JAKA (2-core CPU, one seed each: no bootstrap): PPO and calibrated DemoPPO (demonstrations
# from that PPO run's policy), 1024 envs x 128 steps; evaluation return, pressed and touching
python - <<'PY'
import csv, gzip
from pathlib import Path
from demoppo_jax.experiments.logger import Curve, plot_curves
d = Path("experiments/results/jaka")
runs = {"PPO": ("ppo-cpu-s0", "C0"), "DemoPPO (ratio 0.4)": ("demoppo-cpu-s0", "C1")}
def series(rows, key):
    pts = [(float(r["env_steps"]), float(r[key])) for r in rows if r.get(key) not in (None, "", "nan")]
    return [p[0] for p in pts], [p[1] for p in pts]
panels = {"eval/episode_reward": [], "env/pressed": [], "env/touching": []}
for label, (name, color) in runs.items():
    rows = list(csv.DictReader(gzip.open(d / name / "metrics.csv.gz", "rt")))
    for key, curves in panels.items():
        curves.append(Curve(*series(rows, key), label=label, color=color))
names = {"eval/episode_reward": "evaluation return (16 episodes)",
         "env/pressed": "share of training steps pressed", "env/touching": "share of steps touching"}
plot_curves(d / "fig5-cpu.png", [(names[k], c) for k, c in panels.items()],
            "jaka: PPO vs DemoPPO, 2-core CPU, seed 0", "", figsize=(13, 3.8))
print("wrote", d / "fig5-cpu.png")
PY
# Brax-scale row with the calibrated setting (ant, humanoid; massive preset, seeds 100-102, H100)
report $R/brax/calib-runs --out $R/brax/calib
report $R/brax/calib-runs --metric eval --out $R/brax/calib/eval
# Attribution (GPU, one program of the variants x seeds 0-4 + 200-209): which part earns the gain
for e in hopper ant swimmer humanoid; do
  python -m experiments.attribution $R/attribution/runs/$e-attribution --out $R/attribution \
    --tune-seeds 0-4 > /dev/null && echo "wrote $R/attribution ($e)"
done
# swimmer: PPO's own updates and the policy's log std beside each form (reporting seeds, by epochs)
python - "$R/attribution" <<'PY' && echo "wrote $R/attribution (swimmer updates)"
import sys, pandas as pd
out = sys.argv[1]
d = pd.read_csv(f"{out}/runs/swimmer-attribution/metrics.csv.gz")
d = d[d.seed >= 200]
cols = ["train/policy_updates", "train/kl_stopped", "lfd/separate_updates",
        "train/log_std_mean", "train/approx_kl"]
rows = []
for lo, hi in ((1, 10), (11, 30), (31, 70)):
    g = d[(d.epoch >= lo) & (d.epoch <= hi)].groupby("variant")[cols].mean().round(3)
    rows.append(g.assign(epochs=f"{lo}-{hi}").reset_index())
pd.concat(rows)[["epochs", "variant", *cols]].to_csv(f"{out}/swimmer_updates.csv", index=False)
PY
# swimmer: the calibrated variant at looser PPO target KLs (choosing seeds 0-4, 2-core CPU)
python - "$R/attribution" <<'PY' && echo "wrote $R/attribution (swimmer target KL)"
import sys, pandas as pd
out = sys.argv[1]
d = pd.read_csv(f"{out}/runs/swimmer-kl/metrics.csv.gz")
last = d.epoch.max()
rows = []
for v, g in d.groupby("variant", sort=False):
    per = g.groupby("seed").agg(train_auc=("train/episode_return", "mean"),
                                eval_auc=("eval/episode_reward", "mean"),
                                updates=("train/policy_updates", "mean"),
                                kl_stop=("train/kl_stopped", "mean"))
    end = g[g.epoch > 0.9 * last].groupby("seed")
    per["train_final"] = end["train/episode_return"].mean()
    per["eval_final"] = end["eval/episode_reward"].mean()
    r = {"variant": v, "target_kl": g["ppo.target_kl"].iloc[0], "seeds": len(per)}
    for c in ("train_auc", "train_final", "eval_auc", "eval_final", "updates", "kl_stop"):
        r.update({c: per[c].mean(), f"{c}_min": per[c].min(), f"{c}_max": per[c].max()})
    rows.append(r)
pd.DataFrame(rows).round(3).to_csv(f"{out}/swimmer_kl.csv", index=False)
PY
# swimmer: the same on the reporting seeds 200-209 (2-core CPU), with rliable's IQM and P(X > Y)
python - "$R/attribution" <<'PY' && echo "wrote $R/attribution (swimmer target KL, seeds 200-209)"
import sys, pandas as pd
from demoppo_jax.experiments import stats
out = sys.argv[1]
d = pd.read_csv(f"{out}/runs/swimmer-kl-fresh/metrics.csv.gz")
last = d.epoch.max()
per = {}
for v, g in d.groupby("variant", sort=False):
    p = g.groupby("seed").agg(train_auc=("train/episode_return", "mean"),
                              eval_auc=("eval/episode_reward", "mean"),
                              updates=("train/policy_updates", "mean"),
                              kl_stop=("train/kl_stopped", "mean"))
    p["eval_final"] = g[g.epoch > 0.9 * last].groupby("seed")["eval/episode_reward"].mean()
    per[v] = (g["ppo.target_kl"].iloc[0], p)
cols = ("train_auc", "eval_auc", "eval_final")
rows = []
for v, (kl, p) in per.items():
    r = {"variant": v, "target_kl": kl, "seeds": len(p), "updates": p.updates.mean(),
         "kl_stop": p.kl_stop.mean()}
    for c in cols:
        r.update(zip((f"{c}_iqm", f"{c}_lo", f"{c}_hi"), stats.iqm({"x": p[[c]].to_numpy()})["x"]))
    rows.append(r)
for x, y in (("kmeans_h1_kl03", "kmeans_h1"), ("kmeans_h1_kl03", "ppo"), ("kmeans_h1", "ppo"),
             ("kmeans_h1_kl10", "kmeans_h1_kl03")):
    px, py = per[x][1], per[y][1]
    r = {"variant": f"P({x} > {y})", "seeds": len(px)}
    for c in cols:
        pair = {"q": (px[[c]].to_numpy(), py[[c]].to_numpy())}
        r.update(zip((f"{c}_iqm", f"{c}_lo", f"{c}_hi"),
                     stats.probability_of_improvement(pair)["q"]))
        r[f"{c}_seeds_x_ahead"] = int((px[c] > py[c].reindex(px.index)).sum())
    rows.append(r)
pd.DataFrame(rows).round(3).to_csv(f"{out}/swimmer_kl_fresh.csv", index=False)
PY
# demonstrations that are not all good (2-core CPU; 80 % and 50 % noisy episodes), beside the grid
for share in 80 50; do
  python -m experiments.attribution $R/attribution/runs/hopper-mixed-noise1-$share \
    --reference $R/attribution/runs/hopper-attribution --out $R/attribution \
    --name hopper-mixed-noise1-$share --tune-seeds 0-4 > /dev/null \
    && echo "wrote $R/attribution (mixed, $share %)"
done
python -m experiments.attribution $R/attribution/runs/ant-mixed-noise1-80 \
  --reference $R/attribution/runs/ant-attribution --out $R/attribution \
  --name ant-mixed-noise1-80 --tune-seeds 0-4 > /dev/null && echo "wrote $R/attribution (ant mixed, 80 %)"
python -m experiments.attribution $R/attribution/runs/hopper-weak-80 \
  --reference $R/attribution/runs/hopper-attribution --out $R/attribution \
  --name hopper-weak-80 --tune-seeds 0-4 > /dev/null && echo "wrote $R/attribution (weak policy, 80 %)"
python -m experiments.attribution $R/attribution/runs/hopper-random-80 \
  --reference $R/attribution/runs/hopper-attribution --out $R/attribution \
  --name hopper-random-80 --tune-seeds 0-4 > /dev/null && echo "wrote $R/attribution (random policy, 80 %)"
# which frames the filter keeps, by origin, per 100 k steps (mean over seeds of the epochs' shares)
python - "$R/attribution" <<'PY' && echo "wrote $R/attribution (kept share by origin)"
import sys
import pandas as pd
out, rows = sys.argv[1], []
for name in ("hopper-weak-80-origin", "hopper-random-80"):
    d = pd.read_csv(f"{out}/runs/{name}/metrics.csv.gz")
    d = d[d["variant"] == "kmeans_h09"].assign(block=lambda x: (x["env_steps"] - 1) // 100_000)
    per_seed = d.groupby(["variant", "block", "seed"])[
        ["lfd/selected_frac_bad", "lfd/selected_frac_good", "train/episode_return"]].mean()
    g = per_seed.groupby(["variant", "block"]).mean().reset_index()
    for _, r in g.iterrows():
        rows.append({"demonstrations": name, "variant": r["variant"],
                     "env steps": f"{int(r['block']) * 100}-{int(r['block']) * 100 + 100} k",
                     "kept of bad frames": r["lfd/selected_frac_bad"],
                     "kept of expert frames": r["lfd/selected_frac_good"],
                     "train return": r["train/episode_return"]})
pd.DataFrame(rows).round(3).to_csv(f"{out}/kept_by_origin.csv", index=False)
PY
python -m experiments.attribution $R/attribution/runs/hopper-kl \
  --reference $R/attribution/runs/hopper-attribution --out $R/attribution \
  --name hopper-kl --tune-seeds 0-4 > /dev/null && echo "wrote $R/attribution (hopper target KL)"
# the target-KL choice on the choosing seeds 0-4 (mean over seeds of the run's mean return), with
# each setting's updates per epoch: PPO's of 40, the separate steps' of 40
python - "$R/attribution" <<'PY' && echo "wrote $R/attribution (hopper target KL, choice)"
import sys
import pandas as pd
out = sys.argv[1]
d = pd.read_csv(f"{out}/runs/hopper-kl/kl/metrics.csv.gz")
d = pd.concat([d, pd.read_csv(f"{out}/runs/hopper-kl/control/metrics.csv.gz")])
cols = {"train/episode_return": "train AUC", "train/kl_stopped": "KL-stop rate",
        "train/policy_updates": "PPO updates", "lfd/separate_updates": "separate updates"}
rows = []
for seeds, sel in (("0-4 (choosing)", d["seed"] < 5), ("200-209 (reporting)", d["seed"] >= 200)):
    g = d[sel].groupby(["variant", "seed"])[list(cols)].mean().groupby("variant").mean()
    for v, r in g.iterrows():
        rows.append({"seeds": seeds, "variant": v, **{cols[c]: r[c] for c in cols}})
t = pd.DataFrame(rows).round(3)
best = t[t["seeds"].str.startswith("0-4")].sort_values("train AUC").iloc[-1]["variant"]
t["chosen"] = t["variant"] == best
t.to_csv(f"{out}/hopper-kl_choice.csv", index=False)
PY
