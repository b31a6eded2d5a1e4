"""DAPG (Rajeswaran et al. 2018, "Learning complex dexterous manipulation with deep RL and
demonstrations", eq. 6) on PPO's surrogate: every epoch the demo frames enter the policy
gradient with weight w = lambda0 * lambda1^k, k the epoch, with no selection:

    g = sum_{E} grad log pi(a|s) A(s,a) + sum_{D} grad log pi(a|s) w(s,a)

As a loss per E frame (PPO's surrogate is a mean over E): -(1/|E|) sum_D w log pi(a|s) over
``ratio * |E|`` uniformly drawn demo frames. ``lfd.dapg_weight=paper`` multiplies w by the
largest advantage of E (the paper's w = lambda0 lambda1^k max_E A); ``code`` leaves it out, as
the released mjrl ``DAPG.train_from_paths`` does (its agent advantages are standardised, like
ours). lambda0 = 0.01, lambda1 = 0.95: hand_dapg's dapg/examples/dapg.txt. With
``lfd.bc_pretrain=true`` the policy is behaviour-cloned first, as in the original.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from demoppo_jax.guidance.base import EpochContext, knob
from demoppo_jax.guidance.parts import Composition, EveryFrame, Weight, _broadcast, weight


def dapg_weight(cfg, ctx: EpochContext) -> jax.Array:
    """DAPG's w = lambda0 lambda1^k at epoch k, x E's largest advantage in the paper's form."""
    hp, k = ctx.hparams, ctx.epoch.astype(jnp.float32)
    w = knob(cfg, hp, "lfd.dapg_lambda0") * knob(cfg, hp, "lfd.dapg_lambda1") ** k
    return w * jnp.max(ctx.e_advantage) if cfg.dapg_weight == "paper" else w


@weight
class DAPGWeight(Weight):
    """``lfd.advantage=dapg``: DAPG's w x |D_p| / |E|, so that the term's mean over D_p is
    DAPG's sum over D per E frame."""

    name = "dapg"
    over = "selected"  # the rows the sum runs over: the selected ones, or every sampled one

    def __call__(self, cfg, networks, ctx, sel):
        w = dapg_weight(cfg, ctx)
        n = jnp.sum(sel.mask) if self.over == "selected" else sel.n_active
        return _broadcast(w * n / ctx.e_obs.shape[0], sel.mask.shape[0]), {}


class DAPGRowWeight(DAPGWeight):
    """DAPG's own method: over every sampled frame; logs w itself as lfd/weight."""

    over = "sampled"

    def __call__(self, cfg, networks, ctx, sel):
        w, _ = super().__call__(cfg, networks, ctx, sel)
        return w, {"lfd/weight": dapg_weight(cfg, ctx)}


class DAPG(Composition):
    """``lfd.method=dapg``: every sampled frame, DAPG's weight, form ``lfd.term``."""

    name = "dapg"
    label = "DAPG"  # how tables, curves and the logger name its runs
    selection = EveryFrame(draw_key=lambda key: key)
    weight = DAPGRowWeight()
