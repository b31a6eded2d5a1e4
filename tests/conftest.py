"""Shared helpers for the algorithm tests (pure-JAX probe envs only)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import pytest

from demoppo_jax.guidance import DemoFrames


def make_reach_demos(n: int = 256, size: int = 2, seed: int = 0) -> DemoFrames:
    """Optimal probe_reach demonstrations: obs = target ~ U[-0.8, 0.8]^size, action = obs
    (the optimal action), reward 1, next_obs another random target, never terminal."""
    k_obs, k_next = jax.random.split(jax.random.PRNGKey(seed))
    obs = jax.random.uniform(k_obs, (n, size), minval=-0.8, maxval=0.8)
    return DemoFrames(
        obs=obs,
        next_obs=jax.random.uniform(k_next, (n, size), minval=-0.8, maxval=0.8),
        action=obs,
        reward=jnp.ones((n,)),
        terminated=jnp.zeros((n,)),
    )


@pytest.fixture(scope="session")
def reach_demos_factory():
    """``make_reach_demos`` as a fixture (test modules do not import conftest)."""
    return make_reach_demos


@pytest.fixture(scope="session")
def reach_demos() -> DemoFrames:
    return make_reach_demos()
