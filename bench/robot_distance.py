"""Start vs final fingertip-tomato distance of a trained InMoov policy: python bench/robot_distance.py <run dir>."""

import sys

import jax
import numpy as np

from demoppo_jax import checkpoint as ckpt

policy, trainer, state = ckpt.load_policy(sys.argv[1])
env = trainer.env.unwrapped
n = 8


@jax.jit
def roll(key):
    s = jax.vmap(env.reset)(jax.random.split(key, n))
    d0 = -s.metrics["reward_distance"]

    def f(s, _):
        s = jax.vmap(env.step)(s, policy(s.obs))
        return s, -s.metrics["reward_distance"]

    s, ds = jax.lax.scan(f, s, None, length=200)
    return d0, ds


d0, ds = roll(jax.random.PRNGKey(7))
d0, ds = np.asarray(d0), np.asarray(ds)
print(f"distance after step 1 m: {ds[0].mean():.3f} ± {ds[0].std():.3f}")
print(
    f"final distance m: {ds[-1].mean():.3f} ± {ds[-1].std():.3f}; min over episode {ds.min(0).mean():.3f}; frac within 0.1 m at end {(ds[-1] < 0.1).mean():.2f}"
)
