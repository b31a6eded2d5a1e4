"""Run under XLA_FLAGS=--xla_force_host_platform_device_count=2: 1-device vs 2-device training.

Prints one JSON line: max relative differences of metrics and params between the two runs,
and the shardings seen. Used by tests/test_multidevice.py.
"""

import json
import sys

import jax
import jax.numpy as jnp
import numpy as np

from demoppo_jax.config import LfDConfig, PPOConfig, TrainConfig
from demoppo_jax.guidance import DemoFrames
from demoppo_jax.train import make_train

assert len(jax.devices()) == 2, jax.devices()
ratio = float(sys.argv[1]) if len(sys.argv) > 1 else 0.0
k = jax.random.PRNGKey(3)
obs = jax.random.uniform(k, (256, 2), minval=-0.8, maxval=0.8)
demos = DemoFrames(obs, obs[::-1], obs, jnp.ones(256), jnp.zeros(256))


def run(num_devices):
    cfg = TrainConfig(
        env="probe_reach",
        total_steps=8 * 16 * 4,
        epochs_per_chunk=2,
        seeds=2,
        num_eval_envs=0,
        num_devices=num_devices,
        ppo=PPOConfig(num_envs=8, unroll_length=16, num_minibatches=4, update_epochs=2),
        lfd=LfDConfig(ratio=ratio, num_clusters=3),
    )
    tr = make_train(cfg, demos=demos if ratio > 0 else None)
    ts = tr.init_runs(tr.run_keys(), tr.run_ratios())
    ms = []
    for _ in range(2):
        ts, m = tr.chunk(ts, tr.demos)
        ms.append(jax.device_get(m))
    shard = ts.env_state.obs.sharding
    return ts, ms, str(shard), tr.chunk._cache_size()


a, ma, sa, ca = run(1)
b, mb, sb, cb = run(2)


def rel(x, y):
    x, y = np.asarray(x, np.float64), np.asarray(y, np.float64)
    return float(np.max(np.abs(x - y) / (np.abs(x) + 1e-6))) if x.size else 0.0


metric_diff = max(
    rel(x[key], y[key])
    for x, y in zip(ma, mb)
    for key in x
    if key.startswith("train/") and np.all(np.isfinite(x[key]))
)


def rel_to_scale(x, y):
    """Largest difference relative to the leaf's own scale (a weight near 0 has no meaningful
    relative error of its own)."""
    x, y = np.asarray(x, np.float64), np.asarray(y, np.float64)
    return float(np.max(np.abs(x - y)) / (np.max(np.abs(x)) + 1e-6)) if x.size else 0.0


param_diff = max(
    rel_to_scale(x, y)
    for x, y in zip(jax.tree.leaves(a.policy_params), jax.tree.leaves(b.policy_params))
)
devices_b = sorted({d.id for d in b.env_state.obs.sharding.device_set})
print(
    json.dumps(
        {
            "metric_diff": metric_diff,
            "param_diff": param_diff,
            "sharding_2": sb,
            "devices_2": devices_b,
            "compiles": [ca, cb],
        }
    )
)
