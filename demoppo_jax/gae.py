"""Generalised advantage estimation with correct time-limit bootstrapping."""

from __future__ import annotations

import jax
import jax.numpy as jnp


def td_error(rewards, values, next_values, termination, gamma):
    """One-step TD errors r + gamma (1 - terminal) V(s') - V(s), elementwise."""
    return rewards + gamma * (1.0 - termination) * next_values - values


def compute_gae(
    rewards: jax.Array,
    values: jax.Array,
    next_values: jax.Array,
    termination: jax.Array,
    done: jax.Array,
    gamma: float,
    gae_lambda: float,
) -> tuple[jax.Array, jax.Array]:
    """GAE(gamma, lambda) over a [T, B] rollout.

    Args:
      rewards: [T, B] r_t.
      values: [T, B] V(s_t).
      next_values: [T, B] V(s_{t+1}) of the *true* next state (before any auto-reset), so a
        truncated step bootstraps its value while a terminated one does not.
      termination: [T, B] 1 where s_{t+1} is terminal (no bootstrap).
      done: [T, B] 1 where the episode ended (terminated or truncated): the recursion is cut.
      gamma, gae_lambda: discount and GAE lambda.

    Returns:
      advantages [T, B] and value targets (advantages + values) [T, B].
    """
    deltas = td_error(rewards, values, next_values, termination, gamma)

    def step(acc, x):
        delta, d = x
        acc = delta + gamma * gae_lambda * (1.0 - d) * acc
        return acc, acc

    _, adv = jax.lax.scan(step, jnp.zeros_like(values[0]), (deltas, done), reverse=True)
    return adv, adv + values
