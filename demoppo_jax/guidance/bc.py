"""Behaviour cloning: pre-training on the demonstrations (``bc_init``) and a decaying BC term
beside PPO's loss (``bc_aux``)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import optax
from brax.training.acme import running_statistics

from demoppo_jax.guidance.base import demo_target, knob, num_holdout
from demoppo_jax.guidance.parts import Composition, EveryFrame, Guidance, Weight, _broadcast


def bc_loss(networks, policy_params, normalizer, obs, raw_target) -> jax.Array:
    """Mean squared error of the policy's mean to the demo actions (pre-transform), as mjrl's
    BC: the state-independent log std is left as initialised, so PPO starts exploring."""
    mean, _ = networks.dist_params(policy_params, normalizer, obs)
    return jnp.mean(jnp.sum((mean - raw_target) ** 2, axis=-1))


def behaviour_cloning(key, cfg, networks, policy_params, normalizer, demos, hp):
    """``lfd.bc_steps`` Adam steps (``lfd.bc_lr``) of ``bc_loss`` on minibatches of
    ``lfd.bc_batch`` demo frames (never the held-out ones), after the observation normaliser
    has taken in those frames. Returns (policy params, normaliser, [first, last] BC loss).
    """
    n = demos.obs.shape[0] - num_holdout(cfg, demos.obs.shape[0])
    if networks.normalize_observations:
        normalizer = running_statistics.update(normalizer, demos.obs[:n])
    raw = demo_target(cfg, networks, demos.action, hp)
    tx = optax.adam(cfg.bc_lr)

    def loss(p, idx):
        return bc_loss(networks, p, normalizer, demos.obs[idx], raw[idx])

    def step(carry, k):
        p, opt = carry
        value, g = jax.value_and_grad(loss)(p, jax.random.randint(k, (cfg.bc_batch,), 0, n))
        upd, opt = tx.update(g, opt, p)
        return (optax.apply_updates(p, upd), opt), value

    keys = jax.random.split(key, cfg.bc_steps)
    (policy_params, _), losses = jax.lax.scan(step, (policy_params, tx.init(policy_params)), keys)
    return policy_params, normalizer, jnp.stack([losses[0], losses[-1]])


class BCInit(Guidance):
    """``lfd.method=bc_init``: behaviour-cloning pre-training, then plain PPO (no aux rows)."""

    name = "bc_init"
    label = "BC init + PPO"
    uses_batch = False

    def pretrains(self) -> bool:
        return True


class BCDecay(Weight):
    """bc_aux's weight: decay^k at epoch k (logged as lfd/weight)."""

    name = "bc_decay"

    def __call__(self, cfg, networks, ctx, sel):
        w = knob(cfg, ctx.hparams, "lfd.decay") ** ctx.epoch.astype(jnp.float32)
        return _broadcast(w, sel.mask.shape[0]), {"lfd/weight": w}


class BCAux(Composition):
    """``lfd.method=bc_aux``: every sampled frame (no selection), weight lfd.decay^epoch, form
    ``lfd.term`` (the ``bc_aux`` group: in PPO's loss, unclipped: PPO + a BC term)."""

    name = "bc_aux"
    label = "PPO + BC"
    selection = EveryFrame(draw_key=lambda key: key)
    weight = BCDecay()
