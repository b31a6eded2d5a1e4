"""What every demonstration method receives and returns, and the helpers its parts share.

Each epoch the trainer hands a method an ``EpochContext`` (E, the normaliser, the critic, the
key, the epoch, this run's settings) and gets back a fixed-shape ``AuxBatch`` of demo rows
with a mask and per-row weights, plus metrics (``parts.Guidance``).
"""

from __future__ import annotations

import math
from typing import Any

import jax
import jax.numpy as jnp
from flax import struct

from demoppo_jax.config import LfDConfig


@struct.dataclass
class DemoFrames:
    """Demonstration frames on device: {s, s', r, a} plus termination."""

    obs: jax.Array  # [N, obs_size]
    next_obs: jax.Array  # [N, obs_size]
    action: jax.Array  # [N, action_size] in [-1, 1]
    reward: jax.Array  # [N]
    terminated: jax.Array  # [N] float
    bad: jax.Array | None = None  # [N] float, 1.0 = from an episode the file marks bad (mixes)


@struct.dataclass
class AuxBatch:
    """Fixed-shape demo rows of one epoch: the policy's log-likelihood of them enters the loss."""

    obs: jax.Array  # [M, obs_size] raw observations
    raw_action: jax.Array  # [M, action_size] pre-transform actions (log-prob target)
    weight: jax.Array  # [M] per-row weight (kmeans: the D_p advantage)
    mask: jax.Array  # [M] 1.0 = the row counts
    log_prob: jax.Array | None = None  # [M] log pi_old(raw_action | obs) (clipped term only)


@struct.dataclass
class EpochContext:
    """One run's epoch as a guidance method sees it (E flattened to [N, ...])."""

    key: jax.Array
    epoch: jax.Array  # [] int32 epochs completed before this one
    ratio: jax.Array  # [] the scheduled ratio in force (0 once guidance is off)
    e_obs: jax.Array  # [N, obs_size] raw observations of E
    e_action: jax.Array  # [N, action_size] env actions of E
    e_advantage: jax.Array  # [N] E's (normalised) GAE advantages
    e_td: jax.Array  # [N] E's one-step TD errors under the critic
    policy_params: Any
    value_params: Any
    normalizer: Any  # already updated with E
    demos: DemoFrames
    gamma: jax.Array | float
    reward_scaling: jax.Array | float
    hparams: dict = struct.field(default_factory=dict)  # this run's swept settings


def knob(cfg, hp: dict | None, key: str):
    """Setting ``key`` ("lfd.coef") of this run: traced from ``hp`` when swept, else static."""
    if hp is not None and key in hp:
        return hp[key]
    return getattr(cfg, key.split(".", 1)[1])


def select_mode(mode, options: tuple[str, ...], values: dict[str, jax.Array]) -> jax.Array:
    """``values[mode]``; ``mode`` is a static name or a traced index into ``options`` (an
    option no run takes may be absent from ``values``)."""
    if isinstance(mode, str):
        return values[mode]
    present = [i for i, o in enumerate(options) if o in values]
    out = values[options[present[-1]]]
    for i in reversed(present[:-1]):
        out = jnp.where(mode == i, values[options[i]], out)
    return out


def num_holdout(cfg: LfDConfig, n_frames: int) -> int:
    """Demo frames held out of sampling (the last ones): floor(holdout * N), < N."""
    return min(int(cfg.holdout * n_frames), n_frames - 1)


def max_demo_frames(max_ratio: float, batch_size: int, num_minibatches: int) -> int:
    """Static aux-batch capacity: ceil(ratio * |E|), rounded up to a multiple of the minibatches."""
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


def demo_target(cfg: LfDConfig, networks, action: jax.Array, hp: dict | None) -> jax.Array:
    """The policy's raw (pre-transform) target for demo actions clipped to +-lfd.action_limit."""
    limit = knob(cfg, hp, "lfd.action_limit")
    return networks.env_action_to_raw(jnp.clip(action, -limit, limit))


def sample_frames(key: jax.Array, cfg: LfDConfig, demos: DemoFrames, n: int):
    """``n`` demo frames drawn uniformly with replacement, never the held-out ones."""
    n_demo = demos.obs.shape[0]
    idx = jax.random.randint(key, (n,), 0, n_demo - num_holdout(cfg, n_demo))
    return jax.tree.map(lambda x: x[idx], demos)


def active_rows(ratio: jax.Array, n_e: int, capacity: int) -> tuple[jax.Array, jax.Array]:
    """(mask of the first floor(ratio * |E|) of ``capacity`` rows, their number)."""
    n_active = jnp.floor(ratio * n_e)
    return (jnp.arange(capacity) < n_active).astype(jnp.float32), n_active


def holdout_logprob(cfg: LfDConfig, networks, policy_params, normalizer, demos: DemoFrames,
                    hp: dict | None = None) -> jax.Array:  # fmt: skip
    """Mean log pi(a|s) over the held-out demo frames (NaN when none are held out)."""
    k = num_holdout(cfg, demos.obs.shape[0])
    if k < 1:
        return jnp.array(jnp.nan, jnp.float32)
    mean, log_std = networks.dist_params(policy_params, normalizer, demos.obs[-k:])
    raw = demo_target(cfg, networks, demos.action[-k:], hp)
    return jnp.mean(networks.raw_log_prob(raw, mean, log_std))


def holdout_mismatch(cfg: LfDConfig, networks, policy_params, normalizer, demos: DemoFrames,
                     hp: dict | None = None) -> jax.Array:  # fmt: skip
    """Mean over the held-out demo frames and action dimensions of z^2, z the demo action's
    distance to the policy's mean in its std units (for a Gaussian, 2 / |A| x the log-likelihood
    the policy gives its mean minus the one it gives the demo action): 0 once the policy's mean
    reproduces the demonstrations (``lfd.advantage=adaptive``)."""
    k = max(1, num_holdout(cfg, demos.obs.shape[0]))
    mean, log_std = networks.dist_params(policy_params, normalizer, demos.obs[-k:])
    z = (demo_target(cfg, networks, demos.action[-k:], hp) - mean) * jnp.exp(-log_std)
    return jnp.mean(z * z)


def frames_from_dataset(dataset) -> DemoFrames:
    """``demoppo_jax.demos.DemoDataset`` -> the trainer's ``DemoFrames``."""
    from demoppo_jax.demos import bad_frames

    bad = bad_frames(dataset)
    return DemoFrames(
        obs=jnp.asarray(dataset.obs, jnp.float32),
        next_obs=jnp.asarray(dataset.next_obs, jnp.float32),
        action=jnp.asarray(dataset.action, jnp.float32),
        reward=jnp.asarray(dataset.reward, jnp.float32),
        terminated=jnp.asarray(dataset.terminated, jnp.float32),
        bad=None if bad is None else jnp.asarray(bad, jnp.float32),
    )
