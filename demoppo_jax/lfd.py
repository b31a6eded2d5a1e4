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
from demoppo_jax.config import ADVANTAGES, LfDConfig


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
    log_prob: jax.Array | None = None  # [M] log pi_old(raw_action | obs) (clipped term only)


def num_holdout(cfg: LfDConfig, n_frames: int) -> int:
    """Demo frames held out of D_p sampling (the last ones): floor(holdout * N), < N."""
    return min(int(cfg.holdout * n_frames), n_frames - 1)


def knob(cfg, hp: dict | None, key: str):
    """Setting ``key`` ("lfd.coef") of this run: traced from ``hp`` when swept, else static."""
    if hp is not None and key in hp:
        return hp[key]
    return getattr(cfg, key.split(".", 1)[1])


def select_mode(mode, options: tuple[str, ...], values: dict[str, jax.Array]) -> jax.Array:
    """``values[mode]``; ``mode`` is a static name or a traced index into ``options``."""
    if isinstance(mode, str):
        return values[mode]
    out = values[options[-1]]
    for i in range(len(options) - 2, -1, -1):
        out = jnp.where(mode == i, values[options[i]], out)
    return out


def max_demo_frames(max_ratio: float, batch_size: int, num_minibatches: int) -> int:
    """Static D_p capacity: ceil(ratio * |E|), rounded up to a multiple of the minibatches."""
    n = max(1, math.ceil(max_ratio * batch_size))
    return math.ceil(n / num_minibatches) * num_minibatches


def scheduled_ratio(
    cfg: LfDConfig, ratio: jax.Array, epoch: jax.Array, hp: dict | None = None
) -> jax.Array:
    """The ratio in force at ``epoch``: scheduled while epoch < stop_epoch, 0 afterwards."""
    e = epoch.astype(jnp.float32)
    stop = knob(cfg, hp, "lfd.stop_epoch")
    if cfg.schedule == "linear":
        factor = jnp.maximum(0.0, 1.0 - e / jnp.maximum(stop, 1))
    elif cfg.schedule == "exponential":
        factor = knob(cfg, hp, "lfd.decay") ** e
    else:
        factor = jnp.ones(())
    return jnp.where(epoch < stop, ratio * factor, 0.0)


def _threshold(cfg: LfDConfig, own_dist: jax.Array, hp: dict | None) -> jax.Array:
    h = knob(cfg, hp, "lfd.threshold")
    if cfg.threshold_mode == "quantile":
        return jnp.quantile(own_dist, h)
    return jnp.asarray(h, jnp.float32)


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
    gamma: float | jax.Array,
    reward_scaling: float | jax.Array,
    hp: dict[str, jax.Array] | None = None,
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
      hp: this run's swept settings (``knob``); the frames held out by ``lfd.holdout`` are
        never sampled.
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
    h_obs = _threshold(cfg, km.nearest_distance(x_obs, ko.centroids), hp)
    h_act = _threshold(cfg, km.nearest_distance(x_act, ka.centroids), hp)
    # SAMPLE DEMO FRAMES (NOT THE HELD-OUT ONES) AND SELECT D_p
    n_demo = demos.obs.shape[0]
    di = jax.random.randint(k_demo, (capacity,), 0, n_demo - num_holdout(cfg, n_demo))
    d_obs, d_next, d_act = demos.obs[di], demos.next_obs[di], demos.action[di]
    d_rew, d_term = demos.reward[di], demos.terminated[di]
    n_active = jnp.floor(ratio * n)
    active = jnp.arange(capacity) < n_active
    dist_obs = km.nearest_distance(networks.normalize(normalizer, d_obs), ko.centroids)
    dist_act = km.nearest_distance(d_act, ka.centroids)
    mask = (active & (dist_obs <= h_obs) & (dist_act <= h_act)).astype(jnp.float32)
    # ADVANTAGES OF D_p FRAMES
    mode = knob(cfg, hp, "lfd.advantage")
    adv = {"constant": jnp.full((capacity,), knob(cfg, hp, "lfd.advantage_constant"), jnp.float32)}
    if not (isinstance(mode, str) and mode == "constant"):
        v = networks.value_apply(value_params, normalizer, d_obs)
        v_next = networks.value_apply(value_params, normalizer, d_next)
        td = d_rew * reward_scaling + gamma * (1.0 - d_term) * v_next - v
        adv["td"] = (td - td_mean) / td_std
        adv["td_positive"] = jnp.maximum(adv["td"], 0.0)
    adv = jax.lax.stop_gradient(select_mode(mode, ADVANTAGES, adv))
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
    limit = knob(cfg, hp, "lfd.action_limit")
    target = jnp.clip(d_act, -limit, limit)  # selection used d_act as is
    batch = DpBatch(
        obs=d_obs, raw_action=networks.env_action_to_raw(target), advantage=adv, mask=mask
    )
    return batch, metrics


def holdout_logprob(cfg: LfDConfig, networks, policy_params, normalizer, demos: DemoFrames,
                    hp: dict | None = None) -> jax.Array:  # fmt: skip
    """Mean log pi(a|s) over the held-out demo frames (NaN when none are held out)."""
    k = num_holdout(cfg, demos.obs.shape[0])
    if k < 1:
        return jnp.array(jnp.nan, jnp.float32)
    limit = knob(cfg, hp, "lfd.action_limit")
    obs, act = demos.obs[-k:], jnp.clip(demos.action[-k:], -limit, limit)
    mean, log_std = networks.dist_params(policy_params, normalizer, obs)
    return jnp.mean(networks.raw_log_prob(networks.env_action_to_raw(act), mean, log_std))


def frames_from_dataset(dataset) -> DemoFrames:
    """``demoppo_jax.demos.DemoDataset`` -> the trainer's ``DemoFrames``."""
    return DemoFrames(
        obs=jnp.asarray(dataset.obs, jnp.float32),
        next_obs=jnp.asarray(dataset.next_obs, jnp.float32),
        action=jnp.asarray(dataset.action, jnp.float32),
        reward=jnp.asarray(dataset.reward, jnp.float32),
        terminated=jnp.asarray(dataset.terminated, jnp.float32),
    )
