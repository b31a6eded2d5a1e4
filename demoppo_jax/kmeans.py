"""Jitted K-means (Lloyd's algorithm) with k-means++ or sampled initialisation.

Shapes are static (N points, K clusters), so it compiles into the training epoch. Empty
clusters keep their previous centroid. The loop stops when the largest centroid shift is at
most ``tol`` or after ``max_iters`` iterations.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import struct


@struct.dataclass
class KMeansResult:
    centroids: jax.Array  # [K, D]
    assignments: jax.Array  # [N] int32
    inertia: jax.Array  # [] sum of squared distances to the assigned centroid
    iterations: jax.Array  # [] int32 Lloyd iterations run


def sq_distances(x: jax.Array, c: jax.Array) -> jax.Array:
    """[N, D], [K, D] -> [N, K] squared Euclidean distances (clamped at 0)."""
    d = jnp.sum(x * x, -1)[:, None] - 2.0 * x @ c.T + jnp.sum(c * c, -1)[None, :]
    return jnp.maximum(d, 0.0)


def nearest_distance(x: jax.Array, c: jax.Array) -> jax.Array:
    """[N, D], [K, D] -> [N] Euclidean distance to the nearest centroid."""
    return jnp.sqrt(jnp.min(sq_distances(x, c), axis=-1))


def _init_random(key, x, k):
    idx = jax.random.choice(key, x.shape[0], (k,), replace=False)
    return x[idx]


def _init_kmeans_pp(key, x, k):
    """k-means++: each next centroid drawn with probability proportional to D(x)^2."""
    n = x.shape[0]
    key, k0 = jax.random.split(key)
    first = x[jax.random.randint(k0, (), 0, n)]
    cents = jnp.zeros((k, x.shape[1]), x.dtype).at[0].set(first)
    d2 = jnp.sum((x - first) ** 2, -1)

    def body(i, carry):
        cents, d2, key = carry
        key, ki = jax.random.split(key)
        total = jnp.sum(d2)
        # All points coincide with chosen centroids -> fall back to uniform choice.
        logits = jnp.where(total > 0, jnp.log(jnp.maximum(d2, 1e-30)), jnp.zeros_like(d2))
        idx = jax.random.categorical(ki, logits)
        c = x[idx]
        return cents.at[i].set(c), jnp.minimum(d2, jnp.sum((x - c) ** 2, -1)), key

    cents, _, _ = jax.lax.fori_loop(1, k, body, (cents, d2, key))
    return cents


def kmeans(
    key: jax.Array,
    x: jax.Array,
    k: int,
    max_iters: int = 25,
    tol: float = 1e-4,
    init: str = "kmeans++",
) -> KMeansResult:
    """Clusters x [N, D] into k groups."""
    x = x.astype(jnp.float32)
    cents = _init_kmeans_pp(key, x, k) if init == "kmeans++" else _init_random(key, x, k)

    def assign(c):
        return jnp.argmin(sq_distances(x, c), axis=-1)

    def update(c):
        a = assign(c)
        onehot = jax.nn.one_hot(a, k, dtype=x.dtype)  # [N, K]
        counts = onehot.sum(0)
        sums = onehot.T @ x
        new = jnp.where(counts[:, None] > 0, sums / jnp.maximum(counts, 1.0)[:, None], c)
        return new

    def cond(carry):
        _, shift, i = carry
        return (i < max_iters) & (shift > tol)

    def body(carry):
        c, _, i = carry
        new = update(c)
        shift = jnp.max(jnp.sqrt(jnp.sum((new - c) ** 2, -1)))
        return new, shift, i + 1

    cents, _, iters = jax.lax.while_loop(cond, body, (cents, jnp.array(jnp.inf), jnp.array(0)))
    d2 = sq_distances(x, cents)
    a = jnp.argmin(d2, axis=-1)
    inertia = jnp.sum(jnp.min(d2, axis=-1))
    return KMeansResult(cents, a.astype(jnp.int32), inertia, iters.astype(jnp.int32))
