"""What DemoPPO's guidance adds to a run's epoch, from a saved run (its config and demos).

python bench/lfd_epoch_cost.py RUN_DIR [--stages]

One fused epoch (``jit(Trainer.epoch)``) of the run's DemoPPO config and of the same config at
ratio 0 (PPO), timed alternately in one process (two rounds, after a warm-up call each): the
only fair comparison on a machine whose speed varies hour to hour. ``--stages``: the DemoPPO
epoch's stages instead (``throughput.bench_stages``: collect, prepare, demo_batch, SGD with and
without D_p; one timed call each). The epochs compile with the env's CPU options, as the
trainer's chunk does. One JSON line per timing.
"""

import dataclasses
import json
import sys
import time
from pathlib import Path

import jax

sys.path.insert(0, str(Path(__file__).parent))
import throughput  # noqa: E402  (bench/throughput.py: the stage timings and AOT compile)

from demoppo_jax import checkpoint as ckpt
from demoppo_jax.envs import env_jit
from demoppo_jax.experiments.common import load_demo_frames
from demoppo_jax.train import make_env, make_train

args = [a for a in sys.argv[1:] if not a.startswith("--")]
if len(args) != 1:
    sys.exit("usage: python bench/lfd_epoch_cost.py RUN_DIR [--stages]")
cfg = dataclasses.replace(ckpt.read_config(args[0]), num_eval_envs=0)
if not cfg.lfd.ratio > 0:
    sys.exit(f"{args[0]}: lfd.ratio={cfg.lfd.ratio}; a DemoPPO run (ratio > 0) is needed")
env = make_env(cfg)
demos = load_demo_frames(cfg, env)


def first_state(tr):
    return jax.tree.map(lambda x: x[0], tr.init_runs(tr.run_keys(), tr.run_ratios()))


def show(**row):
    print(json.dumps(row), flush=True)


if "--stages" in sys.argv:
    tr = make_train(cfg, demos=demos, env=env)
    state = tr.init_runs(tr.run_keys(), tr.run_ratios())
    for row in throughput.bench_stages(tr, state, 1, cfg.env, cfg.ppo.num_envs, "demoppo",
                                       calls=1, whole=False, without_dp=True):  # fmt: skip
        show(**row)
    sys.exit(0)

jobs = {}
ppo = dataclasses.replace(cfg, lfd=dataclasses.replace(cfg.lfd, ratio=0.0))
for name, c in (("demoppo", cfg), ("ppo", ppo)):
    tr = make_train(c, demos=demos if c.lfd.ratio > 0 else None, env=env)
    ts = first_state(tr)
    f, lower_s, compile_s = throughput._time_aot(env_jit(tr.env, tr.epoch), ts, tr.demos)
    comp = lower_s + compile_s
    ts, _ = jax.block_until_ready(f(ts, tr.demos))  # warm-up
    jobs[name] = [f, ts, tr.demos, comp]
for rep in range(2):
    for name, job in jobs.items():
        f, ts, d, comp = job
        t = time.perf_counter()
        job[1], _ = jax.block_until_ready(f(ts, d))
        show(epoch=name, rep=rep, s=round(time.perf_counter() - t, 2), compile_s=round(comp, 1))
