"""PPO losses, plus a guidance method's term on its demo rows. Pure functions of (params,
normaliser, data)."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import jax
import jax.numpy as jnp
from flax import struct

if TYPE_CHECKING:  # the demo rows' type; the guidance package imports this module
    from demoppo_jax.guidance.base import AuxBatch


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


def policy_loss(
    policy_params,
    normalizer,
    batch: PPOBatch,
    aux: AuxBatch | None,
    *,
    networks,
    clip_eps: float,
    entropy_coef: float,
    lfd_coef: float = 1.0,
    lfd_form: str | jax.Array = "unclipped",
    aux_term: Callable | None = None,
) -> tuple[jax.Array, dict[str, jax.Array]]:
    """Clipped-surrogate PPO loss on E, minus the entropy bonus, plus ``lfd_coef`` x the
    guidance method's ``aux_term(aux, logp, lfd_form, clip_eps)`` on its demo rows (the
    method's ``term``; ``parts.weighted_loglik`` for the built-in forms)."""
    n = batch.obs.shape[0]
    if aux is None:
        mean, log_std = networks.dist_params(policy_params, normalizer, batch.obs)
        logp = networks.raw_log_prob(batch.raw_action, mean, log_std)
    else:  # E and the demo rows through the policy in one pass: half the kernels per SGD step
        obs = jnp.concatenate([batch.obs, aux.obs])
        mean, log_std = networks.dist_params(policy_params, normalizer, obs)
        logp_all = networks.raw_log_prob(
            jnp.concatenate([batch.raw_action, aux.raw_action]), mean, log_std
        )
        logp, aux_logp = logp_all[:n], logp_all[n:]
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
    if aux is not None:
        if aux_term is None:
            raise ValueError("demo rows need their term: aux_term=<the method's term>")
        term, dp_logp = aux_term(aux, aux_logp, lfd_form, clip_eps)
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
