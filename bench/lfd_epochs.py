"""Per-epoch PPO and D_p quantities of one run, epoch by epoch (no chunking, no checkpoint).

Shows where a DemoPPO run goes non-finite: the D_p log-likelihood, the PPO surrogate, the
approximate KL to the rollout policy and the finiteness of the parameters after every epoch.

  python bench/lfd_epochs.py 5 env=humanoid preset=massive lfd.ratio=0.2 lfd.demos=<file> ...
"""

from __future__ import annotations

import sys
import time

import jax

from demoppo_jax.envs import env_jit
from demoppo_jax.experiments import schema
from demoppo_jax.experiments.common import load_demo_frames, run_compose_app, set_precision
from demoppo_jax.train import make_env, make_train

KEYS = ("train/policy_loss", "train/value_loss", "lfd/loss", "lfd/dp_logprob", "lfd/dp_advantage",
        "lfd/selected_frac", "train/approx_kl", "train/log_std_mean", "health/finite_params",
        "train/episode_return")  # fmt: skip


def run(cfg, epochs: int) -> None:
    set_precision(cfg.matmul_precision)
    config = schema.to_train_config(cfg)
    config.validate()
    env = make_env(config)
    trainer = make_train(config, demos=load_demo_frames(config, env), env=env)
    ts = trainer.init(jax.random.PRNGKey(config.seed))
    epoch = env_jit(env, trainer.epoch)  # JAKA's CPU options
    print("epoch, seconds, " + ", ".join(KEYS))
    for i in range(epochs):
        t = time.perf_counter()
        ts, m = epoch(ts, trainer.demos)
        vals = ", ".join(f"{float(m[k]):.4g}" if k in m else "-" for k in KEYS)
        print(f"{i + 1}, {time.perf_counter() - t:.1f}, {vals}", flush=True)


if __name__ == "__main__":
    schema.register()
    run_compose_app("config", lambda cfg: run(cfg, int(sys.argv[1])), sys.argv[2:])
