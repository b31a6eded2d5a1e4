"""Small PyTree helpers shared by the trainer and the guidance parts."""

from __future__ import annotations

import jax
import jax.numpy as jnp


def keep_where(cond: jax.Array, old, new):
    """``old`` where ``cond`` (a masked update), else ``new``; leaf by leaf."""
    return jax.tree.map(lambda o, n: jnp.where(cond, o, n), old, new)
