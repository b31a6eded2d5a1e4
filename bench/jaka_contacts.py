"""Which JAKA arm bodies touch the moving obstacle, and when (deterministic policy).

python bench/jaka_contacts.py [policy or run dir] [episodes] [--seed=S]

Per arm body: the share of episodes in which it touches the obstacle and its contact steps
(steps with a penetrating contact), split into before the first press and from it on, plus
the contact steps spent while the button is held down. Default policy: the shipped GPU one.
"""

import sys

import jax
import jax.numpy as jnp
import numpy as np

from demoppo_jax import checkpoint as ckpt
from demoppo_jax.envs.jaka.press_button import _contact
from demoppo_jax.envs.wrappers import env_jit

args = [a for a in sys.argv[1:] if not a.startswith("--")]
flags = dict((a.split("=", 1) + [""])[:2] for a in sys.argv[1:] if a.startswith("--"))
path = args[0] if args else "demos/jaka/ppo_2000steps_gpu/policy"
n_ep = int(args[1]) if len(args) > 1 else 16
seed = int(flags.get("--seed", 11))

policy, trainer, _ = ckpt.load_policy(path)
env, T = trainer.env.unwrapped, trainer.env.episode_length
m = env.mj_model
body_of_geom = np.asarray(m.geom_bodyid)


def touched_bodies(data):
    """[nbody] 1 where a geom of that body penetrates the obstacle."""
    con = _contact(data)
    if con.dist.shape[0] == 0:
        return jnp.zeros((m.nbody,))
    g0, g1 = con.geom[:, 0], con.geom[:, 1]
    hit = ((g0 == env._obst_geom) | (g1 == env._obst_geom)) & (con.dist < 0.0)
    other = jnp.where(g0 == env._obst_geom, g1, g0)
    body = jnp.asarray(body_of_geom)[other]
    return jnp.zeros((m.nbody,)).at[body].max(hit.astype(jnp.float32))


@env_jit(env)  # JAKA's CPU options
def rollout(keys):
    state = jax.vmap(env.reset)(keys)

    def step(s, _):
        s = jax.vmap(env.step)(s, policy(s.obs))
        return s, (jax.vmap(touched_bodies)(s.pipeline_state), s.metrics["pressed"])

    _, (touch, pressed) = jax.lax.scan(step, state, None, length=T)
    return touch, pressed  # [T, N, nbody], [T, N]


touch, pressed = jax.device_get(rollout(jax.random.split(jax.random.PRNGKey(seed), n_ep)))
first = np.where(pressed.any(0), pressed.argmax(0), T)  # first pressed step per episode
t = np.arange(T)[:, None]
after = (t >= first[None, :]).astype(float)[..., None]  # [T, N, 1]
held = pressed[..., None]
print(
    f"{path}: {n_ep} episodes x {T} steps (seed {seed}); pressed in "
    f"{pressed.any(0).mean():.0%}, obstacle touched in {touch.any((0, 2)).mean():.0%}; "
    f"contact steps per episode {touch.any(2).sum(0).mean():.1f}"
)
print(
    f"{'body':<14} {'episodes':>8} {'steps/ep':>9} {'before press':>13} {'from press':>11} "
    f"{'while held':>11}"
)
order = np.argsort(-touch.sum((0, 1)))
for b in order:
    steps = touch[..., b]
    if steps.sum() == 0:
        continue
    print(
        f"{m.body(b).name:<14} {steps.any(0).mean():>8.0%} {steps.sum(0).mean():>9.1f} "
        f"{(steps * (1 - after[..., 0])).sum(0).mean():>13.1f} "
        f"{(steps * after[..., 0]).sum(0).mean():>11.1f} "
        f"{(steps * held[..., 0]).sum(0).mean():>11.1f}"
    )
