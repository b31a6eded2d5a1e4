"""A scripted press-and-dodge expert for ``jaka`` (demonstrations without training one).

It reads the observation: joint angles (forward kinematics gives the tool tip), button - tool,
tool - obstacle and the obstacle's direction of motion. With ``ahead`` = how far the obstacle
still has to travel along x to reach the button (< 0 once past it):

* ``-clear_past < ahead < retreat_ahead`` (coming, or not yet clear): move the tool to the
  safe point (x = half the button's x, ``safe_y``, ``safe_z``): high above the base, which
  folds the elbow up, above the capsule's top and behind its sweep. The retreat starts early
  (0.6 m): on the way up the elbow swings out towards the obstacle (0.45 m: contacts in 3 of
  16 2000-step episodes; 0.6 m: none). ``safe_y`` 0.2 (the home pose's) leaves the elbow low
  in the sweep (contacts in 66 % of 32 episodes); 0.05 is so near the base's axis that the IK
  there can get stuck facing away (19 of 100 episodes never press); 0.1: 31 of 32 press,
  none touches (BENCHMARKS.md);
* otherwise: move onto the button, ``press_below`` under its top, to hold the cap down.

Each step moves the tool straight towards its target at up to ``cartesian_step`` (actions
clipped to [-1, 1]); the env's IK keeps the tool pointing down. Needs ``control="cartesian"``.
Deterministic, so it ignores the key.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from mujoco import mjx


def make_policy(
    env,
    retreat_ahead: float = 0.6,
    clear_past: float = 0.3,
    safe_y: float = 0.1,
    safe_z: float = 0.75,
    press_below: float = 0.01,
):
    """``policy(obs [B, obs size], key) -> action [B, 3]`` for a ``JakaPressButton`` ``env``."""
    if env.action_size != 3:
        raise ValueError("the scripted jaka expert needs control='cartesian' (3-D tool actions)")
    sys = env.sys
    data0 = mjx.make_data(sys)

    def one(obs):
        d = data0.replace(qpos=data0.qpos.at[env._arm_qadr].set(obs[:6]))
        tool = mjx.kinematics(sys, d).site_xpos[env._tool_site]
        button = tool + obs[12:15]
        obstacle = tool - obs[15:18]
        ahead = (button[0] - obstacle[0]) * obs[24]
        danger = (ahead < retreat_ahead) & (ahead > -clear_past)
        safe = jnp.stack([0.5 * button[0], jnp.float32(safe_y), jnp.float32(safe_z)])
        press = button - jnp.array([0.0, 0.0, press_below], jnp.float32)
        target = jnp.where(danger, safe, press)
        return jnp.clip((target - tool) / env._cart_step, -1.0, 1.0)

    def policy(obs, key=None):
        del key
        return jax.vmap(one)(obs)

    return policy
