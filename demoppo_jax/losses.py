"""PPO losses and the demonstration term of eq. 5. Pure functions of (params, normaliser, data)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import struct

from demoppo_jax.config import TERMS
from demoppo_jax.lfd import DpBatch, select_mode


@struct.dataclass
class PPOBatch:
    obs: jax.Array  # [N, obs_size]
    raw_action: jax.Array  # [N, action_size]
    log_prob: jax.Array  # [N] log pi_old(raw_action | obs)
    advantage: jax.Array  # [N] (normalised) GAE advantages
    target: jax.Array  # [N] value targets


def approx_kl(log_ratio: jax.Array) -> jax.Array:
    """k3 estimator of KL(pi_old || pi) from log(pi / pi_old): non-negative, unbiased."""
    return jnp.mean(jnp.exp(log_ratio) - 1.0 - log_ratio)


def _lfd_from_logp(dp: DpBatch, logp: jax.Array) -> tuple[jax.Array, jax.Array]:
    n = jnp.maximum(jnp.sum(dp.mask), 1.0)
    term = -jnp.sum(dp.mask * dp.advantage * logp) / n
    return term, jnp.sum(dp.mask * logp) / n


def dp_term(dp: DpBatch, logp: jax.Array, form, clip_eps) -> tuple[jax.Array, jax.Array]:
    """The D_p term of the policy loss in form ``form`` (``lfd.term``; name or traced index).

    unclipped: eq. 5, -(1/|D_p|) sum A log pi(a|s). clipped: PPO's clipped surrogate on D_p,
    -(1/|D_p|) sum min(r A, clip(r, 1 -+ eps) A), r = pi(a|s) / pi_old(a|s); its gradient at
    r = 1 equals eq. 5's. separate: 0 here (its own steps follow PPO's, ``Trainer._sgd``).
    Returns (term, mean log-prob over the selected frames).
    """
    term, mean_logp = _lfd_from_logp(dp, logp)
    terms = {"unclipped": term, "separate": jnp.zeros_like(term)}
    if dp.log_prob is not None:
        r = jnp.exp(logp - dp.log_prob)
        surr = jnp.minimum(r * dp.advantage, jnp.clip(r, 1 - clip_eps, 1 + clip_eps) * dp.advantage)
        terms["clipped"] = -jnp.sum(dp.mask * surr) / jnp.maximum(jnp.sum(dp.mask), 1.0)
    return select_mode(form, TERMS, terms), mean_logp


def lfd_term(policy_params, normalizer, dp: DpBatch, networks) -> tuple[jax.Array, jax.Array]:
    """Eq. 5's demonstration term as a loss: -(1/|D_p|) sum_{D_p} A(s,a) log pi(a|s).

    Masked frames do not contribute; with no frame selected the term is exactly 0.
    Returns (term, mean log-prob over the selected frames).
    """
    mean, log_std = networks.dist_params(policy_params, normalizer, dp.obs)
    return _lfd_from_logp(dp, networks.raw_log_prob(dp.raw_action, mean, log_std))


def policy_loss(
    policy_params,
    normalizer,
    batch: PPOBatch,
    dp: DpBatch | None,
    *,
    networks,
    clip_eps: float,
    entropy_coef: float,
    lfd_coef: float = 1.0,
    lfd_form: str | jax.Array = "unclipped",
) -> tuple[jax.Array, dict[str, jax.Array]]:
    """Clipped-surrogate PPO loss on E, minus the entropy bonus, plus ``lfd_coef`` x eq. 5 term."""
    n = batch.obs.shape[0]
    if dp is None:
        mean, log_std = networks.dist_params(policy_params, normalizer, batch.obs)
        logp = networks.raw_log_prob(batch.raw_action, mean, log_std)
    else:  # E and D_p frames through the policy in one pass: half the kernels per SGD step
        obs = jnp.concatenate([batch.obs, dp.obs])
        mean, log_std = networks.dist_params(policy_params, normalizer, obs)
        logp_all = networks.raw_log_prob(
            jnp.concatenate([batch.raw_action, dp.raw_action]), mean, log_std
        )
        logp, dp_logp_frames = logp_all[:n], logp_all[n:]
        log_std = log_std[:n]
    log_ratio = logp - batch.log_prob
    ratio = jnp.exp(log_ratio)
    surr = jnp.minimum(
        ratio * batch.advantage, jnp.clip(ratio, 1.0 - clip_eps, 1.0 + clip_eps) * batch.advantage
    )
    ppo = -jnp.mean(surr)
    entropy = jnp.mean(networks.entropy(log_std))
    loss = ppo - entropy_coef * entropy
    metrics = {
        "train/policy_loss": ppo,
        "train/entropy": entropy,
        "train/approx_kl": approx_kl(log_ratio),
        "train/clip_frac": jnp.mean((jnp.abs(ratio - 1.0) > clip_eps).astype(jnp.float32)),
    }
    if dp is not None:
        term, dp_logp = dp_term(dp, dp_logp_frames, lfd_form, clip_eps)
        loss = loss + lfd_coef * term
        metrics["lfd/loss"] = term
        metrics["lfd/dp_logprob"] = dp_logp
        metrics["lfd/loss_share"] = jnp.abs(lfd_coef * term) / (
            jnp.abs(ppo) + jnp.abs(lfd_coef * term) + 1e-8
        )
    return loss, metrics


def value_loss(value_params, normalizer, batch: PPOBatch, *, networks):
    """0.5 * mean squared error to the GAE value targets."""
    v = networks.value_apply(value_params, normalizer, batch.obs)
    loss = 0.5 * jnp.mean((v - batch.target) ** 2)
    return loss, {"train/value_loss": loss}
