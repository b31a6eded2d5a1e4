"""Start vs final fingertip-tomato distance of a trained InMoov policy.

python bench/robot_distance.py <run dir>
"""

import sys

import jax
import numpy as np

from demoppo_jax import checkpoint as ckpt

policy, trainer, state = ckpt.load_policy(sys.argv[1])
env = trainer.env.unwrapped
N, T = 8, trainer.env.episode_length


@jax.jit
def roll(key):
    s = jax.vmap(env.reset)(jax.random.split(key, N))

    def f(s, _):
        s = jax.vmap(env.step)(s, policy(s.obs))
        return s, -s.metrics["reward_distance"]

    return jax.lax.scan(f, s, None, length=T)[1]


ds = np.asarray(roll(jax.random.PRNGKey(7)))  # [T, N] distance after each step
print(f"distance after step 1: {ds[0].mean():.3f} ± {ds[0].std():.3f} m")
print(f"distance at the end:   {ds[-1].mean():.3f} ± {ds[-1].std():.3f} m")
print(f"closest in episode:    {ds.min(0).mean():.3f} m; within 0.1 m at the end: "
      f"{(ds[-1] < 0.1).mean():.0%}")  # fmt: skip
