"""Demonstration guidance (paper section III): D_p selection by K-means similarity to E.

Each epoch: K-means over E's normalised observations and, separately, its actions; sample
``ratio * |E|`` demo frames (a static maximum with a mask, so the ratio may be traced); a frame
is *promising* when its distance to the nearest observation centroid AND to the nearest action
centroid are both within H. The result is a fixed-shape ``DpBatch`` whose mask marks D_p.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
from flax import struct

from demoppo_jax import kmeans as km
from demoppo_jax.config import LfDConfig


@struct.dataclass
class DemoFrames:
    """Demonstration frames on device: {s, s', r, a} plus termination."""

    obs: jax.Array  # [N, obs_size]
    next_obs: jax.Array  # [N, obs_size]
    action: jax.Array  # [N, action_size] in [-1, 1]
    reward: jax.Array  # [N]
    terminated: jax.Array  # [N] float


@struct.dataclass
class DpBatch:
    """Fixed-shape D_p tensor: sampled demo frames, their advantages and the selection mask."""

    obs: jax.Array  # [M, obs_size] raw observations
    raw_action: jax.Array  # [M, action_size] pre-transform actions (log-prob target)
    advantage: jax.Array  # [M]
    mask: jax.Array  # [M] 1.0 = in D_p


def max_demo_frames(max_ratio: float, batch_size: int, num_minibatches: int) -> int:
    """Static D_p capacity: ceil(ratio * |E|), rounded up to a multiple of the minibatches."""
    n = max(1, math.ceil(max_ratio * batch_size))
    return math.ceil(n / num_minibatches) * num_minibatches


def scheduled_ratio(cfg: LfDConfig, ratio: jax.Array, epoch: jax.Array) -> jax.Array:
    """The ratio in force at ``epoch``: scheduled while epoch < stop_epoch, 0 afterwards."""
    e = epoch.astype(jnp.float32)
    if cfg.schedule == "linear":
        factor = jnp.maximum(0.0, 1.0 - e / max(cfg.stop_epoch, 1))
    elif cfg.schedule == "exponential":
        factor = cfg.decay**e
    else:
        factor = jnp.ones(())
    return jnp.where(epoch < cfg.stop_epoch, ratio * factor, 0.0)


def _threshold(cfg: LfDConfig, own_dist: jax.Array) -> jax.Array:
    if cfg.threshold_mode == "quantile":
        return jnp.quantile(own_dist, cfg.threshold)
    return jnp.asarray(cfg.threshold, jnp.float32)


def build_dp_batch(
    key: jax.Array,
    cfg: LfDConfig,
    networks,
    value_params,
    normalizer,
    e_obs: jax.Array,
    e_action: jax.Array,
    demos: DemoFrames,
    capacity: int,
    ratio: jax.Array,
    td_mean: jax.Array,
    td_std: jax.Array,
    gamma: float,
    reward_scaling: float,
) -> tuple[DpBatch, dict[str, jax.Array]]:
    """Selects D_p for one epoch.

    Args:
      e_obs: [N, obs_size] raw observations of E; e_action: [N, action_size] env actions.
      demos: the full demonstration set; ``capacity`` frames are sampled (with replacement)
        and the first ``floor(ratio * N)`` of them are eligible.
      td_mean, td_std: mean/std of E's own one-step TD errors under the same critic; D_p's TD
        errors are standardised with them, so A > 0 means "better than the agent's average
        transition" (a like-for-like comparison: GAE statistics would mix a multi-step
        estimator into a one-step one and flip the sign while the critic is still untrained).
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
    x_obs = networks.normalize(normalizer, x_obs)
    k_a = cfg.num_action_clusters or cfg.num_clusters
    # K-MEANS OVER OBSERVATIONS AND, SEPARATELY, ACTIONS
    ko = km.kmeans(
        k_obs, x_obs, cfg.num_clusters, cfg.kmeans_iters, cfg.kmeans_tol, cfg.kmeans_init
    )
    ka = km.kmeans(k_act, x_act, k_a, cfg.kmeans_iters, cfg.kmeans_tol, cfg.kmeans_init)
    h_obs = _threshold(cfg, km.nearest_distance(x_obs, ko.centroids))
    h_act = _threshold(cfg, km.nearest_distance(x_act, ka.centroids))
    # SAMPLE DEMO FRAMES AND SELECT D_p
    di = jax.random.randint(k_demo, (capacity,), 0, demos.obs.shape[0])
    d_obs, d_next, d_act = demos.obs[di], demos.next_obs[di], demos.action[di]
    d_rew, d_term = demos.reward[di], demos.terminated[di]
    n_active = jnp.floor(ratio * n)
    active = jnp.arange(capacity) < n_active
    dist_obs = km.nearest_distance(networks.normalize(normalizer, d_obs), ko.centroids)
    dist_act = km.nearest_distance(d_act, ka.centroids)
    mask = (active & (dist_obs <= h_obs) & (dist_act <= h_act)).astype(jnp.float32)
    # ADVANTAGES OF D_p FRAMES
    if cfg.advantage == "constant":
        adv = jnp.full((capacity,), cfg.advantage_constant, jnp.float32)
    else:
        v = networks.value_apply(value_params, normalizer, d_obs)
        v_next = networks.value_apply(value_params, normalizer, d_next)
        td = d_rew * reward_scaling + gamma * (1.0 - d_term) * v_next - v
        adv = (td - td_mean) / td_std
        if cfg.advantage == "td_positive":
            adv = jnp.maximum(adv, 0.0)
    adv = jax.lax.stop_gradient(adv)
    n_sel = jnp.sum(mask)
    metrics = {
        "lfd/ratio": ratio,
        "lfd/sampled": jnp.sum(active.astype(jnp.float32)),
        "lfd/selected": n_sel,
        "lfd/selected_frac": n_sel / jnp.maximum(n_active, 1.0),
        "lfd/obs_inertia": ko.inertia / m,
        "lfd/act_inertia": ka.inertia / m,
        "lfd/obs_kmeans_iters": ko.iterations.astype(jnp.float32),
        "lfd/act_kmeans_iters": ka.iterations.astype(jnp.float32),
        "lfd/obs_threshold": h_obs,
        "lfd/act_threshold": h_act,
        "lfd/dp_advantage": jnp.sum(mask * adv) / jnp.maximum(n_sel, 1.0),
    }
    target = jnp.clip(d_act, -cfg.action_limit, cfg.action_limit)  # selection used d_act as is
    batch = DpBatch(
        obs=d_obs, raw_action=networks.env_action_to_raw(target), advantage=adv, mask=mask
    )
    return batch, metrics


def frames_from_dataset(dataset) -> DemoFrames:
    """``demoppo_jax.demos.DemoDataset`` -> the trainer's ``DemoFrames``."""
    return DemoFrames(
        obs=jnp.asarray(dataset.obs, jnp.float32),
        next_obs=jnp.asarray(dataset.next_obs, jnp.float32),
        action=jnp.asarray(dataset.action, jnp.float32),
        reward=jnp.asarray(dataset.reward, jnp.float32),
        terminated=jnp.asarray(dataset.terminated, jnp.float32),
    )
