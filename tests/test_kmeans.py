"""Jitted K-means against a NumPy Lloyd reference, blob recovery, empty clusters, iteration cap."""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from demoppo_jax.guidance import kmeans as km


def _np_lloyd(x, init, max_iters, tol):
    """Reference Lloyd in float64 with the library's rules: stop when the largest centroid
    shift is <= tol or after max_iters iterations; an empty cluster keeps its centroid."""
    x = np.asarray(x, np.float64)
    c = np.asarray(init, np.float64).copy()
    k = c.shape[0]
    iters = 0
    shift = np.inf
    while iters < max_iters and shift > tol:
        d2 = ((x[:, None, :] - c[None]) ** 2).sum(-1)
        a = d2.argmin(1)
        new = c.copy()
        for j in range(k):
            if np.any(a == j):
                new[j] = x[a == j].mean(0)
        shift = np.sqrt(((new - c) ** 2).sum(-1)).max()
        c = new
        iters += 1
    d2 = ((x[:, None, :] - c[None]) ** 2).sum(-1)
    return c, d2.argmin(1), d2.min(1).sum(), iters


@functools.partial(jax.jit, static_argnames=("k", "max_iters", "init"))
def _kmeans(key, x, k, max_iters=25, tol=1e-4, init="random"):
    return km.kmeans(key, x, k, max_iters, tol, init)


def _blobs(centres, n_per, scale, seed):
    rng = np.random.default_rng(seed)
    pts = [rng.normal(c, scale, size=(n_per, len(c))) for c in centres]
    labels = np.repeat(np.arange(len(centres)), n_per)
    return np.concatenate(pts).astype(np.float32), labels


def test_matches_numpy_lloyd_from_same_init():
    # Overlapping blobs in 3-D so Lloyd needs several iterations.
    x, _ = _blobs([(0, 0, 0), (1.5, 0, 0), (0, 1.5, 1), (1, 1, -1)], 60, 0.8, seed=3)
    key = jax.random.PRNGKey(11)
    k = 5
    # The library's init='random' draws k distinct rows with this key; replicate it.
    init = np.asarray(km._init_random(key, jnp.asarray(x), k))
    res = _kmeans(key, jnp.asarray(x), k=k, max_iters=100, tol=1e-6)
    c_ref, a_ref, inertia_ref, it_ref = _np_lloyd(x, init, 100, 1e-6)
    assert int(res.iterations) > 2  # a non-trivial run
    np.testing.assert_array_equal(np.asarray(res.assignments), a_ref)
    np.testing.assert_allclose(float(res.inertia), inertia_ref, rtol=1e-4)
    np.testing.assert_allclose(res.centroids, c_ref, rtol=1e-4, atol=1e-5)
    assert abs(int(res.iterations) - it_ref) <= 1  # float32 vs float64 near the tolerance


def test_recovers_three_separated_blobs():
    centres = np.array([(-5.0, 0.0), (5.0, 0.0), (0.0, 6.0)])
    x, labels = _blobs(centres, 50, 0.3, seed=0)
    res = _kmeans(jax.random.PRNGKey(0), jnp.asarray(x), k=3, init="kmeans++")
    a = np.asarray(res.assignments)
    # Each blob is exactly one cluster and the clusters are distinct.
    cluster_of_blob = [np.unique(a[labels == b]) for b in range(3)]
    assert all(len(c) == 1 for c in cluster_of_blob)
    assert len({int(c[0]) for c in cluster_of_blob}) == 3
    for b, c in enumerate(cluster_of_blob):
        np.testing.assert_allclose(res.centroids[int(c[0])], centres[b], atol=0.15)
    np.testing.assert_allclose(float(res.inertia), ((x - centres[labels]) ** 2).sum(), rtol=0.05)


def test_empty_cluster_keeps_centroid_pigeonhole():
    # Only two distinct points (20 copies each) and k = 3: any 3 initial centroids drawn from
    # the data contain a duplicate. argmin breaks the tie towards the lower index, so the
    # higher twin never gets a point; it must keep its initial centroid (no NaN from 0/0).
    x = np.concatenate([np.zeros((20, 2)), np.full((20, 2), 5.0)]).astype(np.float32)
    key = jax.random.PRNGKey(4)
    c0 = np.asarray(km._init_random(key, jnp.asarray(x), 3))
    res = _kmeans(key, jnp.asarray(x), k=3, max_iters=10, tol=0.0)
    c = np.asarray(res.centroids)
    assert np.all(np.isfinite(c))
    empty = [j for j in range(3) if j not in np.asarray(res.assignments)]
    assert len(empty) == 1
    np.testing.assert_array_equal(c[empty[0]], c0[empty[0]])
    assert float(res.inertia) == 0.0


def test_empty_cluster_keeps_centroid_while_its_twin_moves():
    # 20 x (0, 0), one (1, 0), 20 x (5, 5); a key whose random init puts two centroids at
    # (0, 0). After one Lloyd step the lower twin has taken all 21 left points and moved to
    # (1/21, 0); the empty upper twin must still sit at its initial (0, 0).
    x = np.concatenate([np.zeros((20, 2)), [[1.0, 0.0]], np.full((20, 2), 5.0)]).astype(np.float32)
    xj = jnp.asarray(x)
    keys = jax.random.split(jax.random.PRNGKey(0), 256)
    inits = np.asarray(jax.vmap(lambda k: km._init_random(k, xj, 3))(keys))
    at_zero = (np.abs(inits).sum(-1) == 0).sum(-1)  # centroids at exactly (0, 0)
    i = int(np.argmax(at_zero >= 2))
    assert at_zero[i] >= 2
    key, c0 = keys[i], inits[i]
    res = _kmeans(key, xj, k=3, max_iters=1, tol=0.0)
    c = np.asarray(res.centroids)
    twins = np.nonzero(np.abs(c0).sum(-1) == 0)[0][:2]
    lo, hi = int(twins[0]), int(twins[1])
    np.testing.assert_allclose(c[lo], [1.0 / 21.0, 0.0], rtol=1e-6)
    np.testing.assert_array_equal(c[hi], c0[hi])
    # assignments are w.r.t. the final centroids; the NumPy reference agrees on every step.
    for iters in (1, 2, 10):
        res = _kmeans(key, xj, k=3, max_iters=iters, tol=0.0)
        c_ref, a_ref, _, _ = _np_lloyd(x, c0, iters, 0.0)
        np.testing.assert_allclose(res.centroids, c_ref, atol=1e-6)
        np.testing.assert_array_equal(np.asarray(res.assignments), a_ref)


@pytest.mark.parametrize("cap", [1, 2, 3])
def test_iteration_cap(cap):
    x, _ = _blobs([(0, 0), (1, 0), (0, 1), (1, 1)], 40, 0.5, seed=5)
    key = jax.random.PRNGKey(2)
    init = np.asarray(km._init_random(key, jnp.asarray(x), 6))
    res = _kmeans(key, jnp.asarray(x), k=6, max_iters=cap, tol=0.0)
    assert int(res.iterations) == cap
    c_ref, a_ref, inertia_ref, it_ref = _np_lloyd(x, init, cap, 0.0)
    assert it_ref == cap
    np.testing.assert_allclose(res.centroids, c_ref, rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(float(res.inertia), inertia_ref, rtol=1e-4)
    # Uncapped, the same problem takes more iterations than the cap.
    full = _kmeans(key, jnp.asarray(x), k=6, max_iters=200, tol=0.0)
    assert int(full.iterations) > cap


def test_nearest_distance_vs_numpy():
    rng = np.random.default_rng(1)
    x = rng.normal(size=(97, 4)).astype(np.float32)
    c = rng.normal(size=(7, 4)).astype(np.float32)
    ref = np.sqrt(((x[:, None].astype(np.float64) - c[None]) ** 2).sum(-1)).min(1)
    np.testing.assert_allclose(
        km.nearest_distance(jnp.asarray(x), jnp.asarray(c)), ref, rtol=1e-5, atol=1e-5
    )
    # Points that are centroids are at distance 0 (the clamp keeps sqrt real).
    d0 = km.nearest_distance(jnp.asarray(c[:3]), jnp.asarray(c))
    np.testing.assert_allclose(d0, 0.0, atol=2e-3)
    assert np.all(np.isfinite(np.asarray(d0)))


def _dot_precisions(jaxpr):
    """Every dot_general's precision in a jaxpr and its sub-jaxprs (loops, conds)."""
    for eqn in jaxpr.eqns:
        if eqn.primitive.name == "dot_general":
            yield eqn.params["precision"]
        for p in eqn.params.values():
            for sub in p if isinstance(p, (tuple, list)) else [p]:
                inner = getattr(sub, "jaxpr", sub)
                if hasattr(inner, "eqns"):
                    yield from _dot_precisions(inner)


def test_distances_and_centroids_are_full_float32_whatever_the_global_precision():
    # a GPU's default matmul precision is TF32, which loses far points' distances in
    # |x|^2 - 2 x.c + |c|^2; K-means' matmuls carry their own precision
    x = jnp.ones((6, 3))
    with jax.default_matmul_precision("bfloat16"):
        jaxpr = jax.make_jaxpr(lambda x: km.kmeans(jax.random.PRNGKey(0), x, 2))(x).jaxpr
    highest = jax.lax.Precision.HIGHEST
    assert list(_dot_precisions(jaxpr)) == [(highest, highest)] * 3
