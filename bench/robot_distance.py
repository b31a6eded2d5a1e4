"""Task statistics of a trained robot policy (deterministic, 8 episodes, randomised targets).

inmoov: fingertip-tomato distance after the first step vs at the end (and within 0.1 m);
jaka: tool-button distance, fraction of episodes that pressed the button, obstacle contacts.

python bench/robot_distance.py <run dir or exported policy dir> [episodes]
"""

import sys

import jax
import numpy as np

from demoppo_jax import checkpoint as ckpt

policy, trainer, _ = ckpt.load_policy(sys.argv[1])
env = trainer.env.unwrapped
N, T = (int(sys.argv[2]) if len(sys.argv) > 2 else 8), trainer.env.episode_length
name = trainer.config.env
KEYS = {"inmoov": ("reward_distance",), "jaka": ("dist", "pressed", "contacts")}
if name not in KEYS:
    sys.exit(f"robot_distance: env {name!r} is not a robot; valid: {', '.join(KEYS)}")


@jax.jit
def roll(key):
    s = jax.vmap(env.reset)(jax.random.split(key, N))

    def f(s, _):
        s = jax.vmap(env.step)(s, policy(s.obs))
        return s, {k: s.metrics[k] for k in KEYS[name]}

    return jax.lax.scan(f, s, None, length=T)[1]


m = jax.device_get(roll(jax.random.PRNGKey(7)))  # each [T, N]
ds = np.asarray(-m["reward_distance"] if name == "inmoov" else m["dist"])
what = "fingertip-tomato" if name == "inmoov" else "tool-button"
print(f"{name}: {N} episodes of {T} steps")
print(f"{what} distance after step 1: {ds[0].mean():.3f} ± {ds[0].std():.3f} m")
print(f"{what} distance at the end:   {ds[-1].mean():.3f} ± {ds[-1].std():.3f} m")
print(f"closest in episode: {ds.min(0).mean():.3f} m; within 0.1 m at the end: "
      f"{(ds[-1] < 0.1).mean():.0%}")  # fmt: skip
if name == "jaka":
    pressed, contacts = np.asarray(m["pressed"]), np.asarray(m["contacts"])
    print(f"button pressed at some step: {(pressed.max(0) > 0).mean():.0%} of episodes; "
          f"pressed at the end: {(pressed[-1] > 0).mean():.0%}; steps pressed: "
          f"{pressed.mean():.0%}")  # fmt: skip
    print(f"arm-obstacle contacts: {(contacts.max(0) > 0).mean():.0%} of episodes touched; "
          f"{contacts.sum(0).mean():.1f} contact-steps per episode")  # fmt: skip
