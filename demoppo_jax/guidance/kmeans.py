"""The paper's method (section III): D_p selected by K-means similarity to E.

Each epoch: K-means (Lloyd's algorithm, k-means++ or sampled initialisation) over E's normalised
observations and, separately, its actions; sample ``ratio * |E|`` demo frames (a static maximum
with a mask, so the ratio may be traced); a frame is *promising* when its distance to the
nearest observation centroid AND to the nearest action centroid are both within H. Its weight
in eq. 5 is its advantage. Shapes are static (N points, K clusters); empty clusters keep their
previous centroid; Lloyd stops when the largest centroid shift is at most ``tol`` or after
``max_iters`` iterations.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import struct

from demoppo_jax.guidance.base import DemoFrames, active_rows, knob, sample_frames
from demoppo_jax.guidance.parts import Composition, Selected, Selection, selection


@struct.dataclass
class KMeansResult:
    centroids: jax.Array  # [K, D]
    assignments: jax.Array  # [N] int32
    inertia: jax.Array  # [] sum of squared distances to the assigned centroid
    iterations: jax.Array  # [] int32 Lloyd iterations run


# full float32 matmuls whatever jax_default_matmul_precision says: at a GPU's default (TF32) the
# expansion |x|^2 - 2 x.c + |c|^2 loses the distances of points far from the origin
_EXACT = jax.lax.Precision.HIGHEST


def sq_distances(x: jax.Array, c: jax.Array) -> jax.Array:
    """[N, D], [K, D] -> [N, K] squared Euclidean distances (clamped at 0)."""
    xc = jnp.matmul(x, c.T, precision=_EXACT)
    d = jnp.sum(x * x, -1)[:, None] - 2.0 * xc + jnp.sum(c * c, -1)[None, :]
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
        sums = jnp.matmul(onehot.T, x, precision=_EXACT)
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


def _threshold(cfg, own_dist: jax.Array, hp: dict | None) -> jax.Array:
    h = knob(cfg, hp, "lfd.threshold")
    if cfg.threshold_mode == "quantile":
        return jnp.quantile(own_dist, h)
    return jnp.asarray(h, jnp.float32)


@struct.dataclass
class DpSelection:
    """One epoch's D_p selection (``select_dp``): what K-means saw, its fits, H, the sampled
    demo frames, their distances and the D_p mask. Arrays over frames have ``capacity`` rows."""

    obs_points: jax.Array  # [m, obs_size] E's normalised observations K-means clustered
    act_points: jax.Array  # [m, action_size] E's actions K-means clustered
    obs_kmeans: KMeansResult  # over obs_points
    act_kmeans: KMeansResult  # over act_points
    obs_threshold: jax.Array  # [] H for observation distances
    act_threshold: jax.Array  # [] H for action distances
    frames: DemoFrames  # [capacity] sampled demo frames (raw observations)
    dist_obs: jax.Array  # [capacity] normalised obs -> nearest observation centroid
    dist_act: jax.Array  # [capacity] action -> nearest action centroid
    active: jax.Array  # [capacity] 1.0 for the first floor(ratio * |E|) rows
    n_active: jax.Array  # [] their number
    mask: jax.Array  # [capacity] 1.0 = in D_p: active and within H on both distances
    num_points: int = struct.field(pytree_node=False)  # m, the points K-means saw (static)


def select_dp(cfg, normalize, key: jax.Array, e_obs: jax.Array, e_action: jax.Array,
              demos: DemoFrames, ratio, capacity: int, hp: dict | None = None):  # fmt: skip
    """The paper's D_p selection on one batch E, a ``DpSelection`` (``KMeansFilter``
    calls this).

    K-means over (a subsample of at most ``lfd.kmeans_max_points`` of) E's observations,
    normalised by ``normalize`` (obs -> normalised obs), and separately over its actions; H is
    ``lfd.threshold`` (the q-quantile of E's own nearest-centroid distances in quantile mode);
    ``capacity`` demo frames are sampled (never the held-out ones) and a frame is in D_p when
    it is active (among the first floor(ratio * |E|)) and both its distances are within H.
    ``cfg`` is an ``LfDConfig``; ``hp``: traced settings (``knob``), e.g. ``{"lfd.threshold": q}``.
    """
    k_sub, k_obs, k_act, k_demo = jax.random.split(key, 4)
    n = e_obs.shape[0]
    # SUBSAMPLE E FOR K-MEANS
    m = min(n, cfg.kmeans_max_points)
    if m < n:
        idx = jax.random.choice(k_sub, n, (m,), replace=False)
        x_obs, x_act = e_obs[idx], e_action[idx]
    else:
        x_obs, x_act = e_obs, e_action
    x_obs = normalize(x_obs)
    k_a = cfg.num_action_clusters or cfg.num_clusters
    # K-MEANS OVER OBSERVATIONS AND, SEPARATELY, ACTIONS
    ko = kmeans(k_obs, x_obs, cfg.num_clusters, cfg.kmeans_iters, cfg.kmeans_tol,
                cfg.kmeans_init)  # fmt: skip
    ka = kmeans(k_act, x_act, k_a, cfg.kmeans_iters, cfg.kmeans_tol, cfg.kmeans_init)
    h_obs = _threshold(cfg, nearest_distance(x_obs, ko.centroids), hp)
    h_act = _threshold(cfg, nearest_distance(x_act, ka.centroids), hp)
    # SAMPLE DEMO FRAMES (NOT THE HELD-OUT ONES) AND SELECT D_p
    d = sample_frames(k_demo, cfg, demos, capacity)
    active, n_active = active_rows(ratio, n, capacity)
    dist_obs = nearest_distance(normalize(d.obs), ko.centroids)
    dist_act = nearest_distance(d.action, ka.centroids)
    mask = active * ((dist_obs <= h_obs) & (dist_act <= h_act)).astype(jnp.float32)
    return DpSelection(x_obs, x_act, ko, ka, h_obs, h_act, d, dist_obs, dist_act, active, n_active,
                     mask, m)  # fmt: skip


@selection
class KMeansFilter(Selection):
    """The paper's: a sampled frame counts when both its distances, to E's nearest observation
    centroid and to its nearest action centroid, are within H (``select_dp``). Logs K-means's
    inertia, iterations and H."""

    name = "kmeans"

    def __call__(self, cfg, networks, ctx, capacity):
        sel = select_dp(cfg, lambda x: networks.normalize(ctx.normalizer, x), ctx.key, ctx.e_obs,
                        ctx.e_action, ctx.demos, ctx.ratio, capacity, ctx.hparams)  # fmt: skip
        ko, ka, m = sel.obs_kmeans, sel.act_kmeans, sel.num_points
        metrics = {
            "lfd/obs_inertia": ko.inertia / m,
            "lfd/act_inertia": ka.inertia / m,
            "lfd/obs_kmeans_iters": ko.iterations.astype(jnp.float32),
            "lfd/act_kmeans_iters": ka.iterations.astype(jnp.float32),
            "lfd/obs_threshold": sel.obs_threshold,
            "lfd/act_threshold": sel.act_threshold,
        }
        return Selected(frames=sel.frames, active=sel.active, n_active=sel.n_active,
                        mask=sel.mask, metrics=metrics)  # fmt: skip


class KMeansGuidance(Composition):
    """``lfd.method=kmeans``: selection ``lfd.selection`` (the paper's K-means filter, or
    none), weight ``lfd.advantage``, form ``lfd.term``."""

    name = "kmeans"
    label = "DemoPPO"  # how tables, curves and the logger name its runs
