"""A guided method is three parts: a ``Selection`` (which demo frames count), a ``Weight`` (each
frame's weight) and an ``UpdateForm`` (how their weighted log-likelihood moves the policy).

``Composition`` is a method built from one of each. A slot holds a part, or the name of a
categorical setting (``"lfd.selection"``, ``"lfd.advantage"``, ``"lfd.term"``) whose value picks
a registered part per run; when that setting is swept it is traced as an index, every part the
runs use is computed and each run takes its own. Parts register by name (``@selection``,
``@weight``, ``@form``); the built-in names are the setting's options in ``config.py``.
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

import jax
import jax.numpy as jnp
import optax
from flax import struct

from demoppo_jax import losses
from demoppo_jax.config import TERMS, LfDConfig, sweepable_fields
from demoppo_jax.gae import td_error
from demoppo_jax.guidance.base import (
    AuxBatch,
    DemoFrames,
    EpochContext,
    active_rows,
    demo_target,
    holdout_mismatch,
    knob,
    sample_frames,
    select_mode,
)
from demoppo_jax.utils import keep_where


@struct.dataclass
class Selected:
    """A selection's result over ``capacity`` sampled demo frames."""

    frames: DemoFrames  # [capacity] sampled frames (raw observations)
    active: jax.Array  # [capacity] 1.0 for the first floor(ratio * |E|) rows
    n_active: jax.Array  # [] their number
    mask: jax.Array  # [capacity] 1.0 = the row counts (active and selected)
    metrics: dict = struct.field(default_factory=dict)


class Selection:
    """Which sampled demo frames count. Selections that share a categorical slot draw the same
    frames from ``ctx`` (only their masks differ), so a swept selection compares like with like."""

    name: ClassVar[str]

    def __call__(self, cfg, networks, ctx: EpochContext, capacity: int) -> Selected:
        raise NotImplementedError


class Weight:
    """Each selected frame's weight in the demo term: ([capacity] weights, metrics)."""

    name: ClassVar[str]

    def __call__(self, cfg, networks, ctx: EpochContext, sel: Selected):
        raise NotImplementedError


class UpdateForm:
    """How the rows' weighted log-likelihood moves the policy: ``term`` enters PPO's minibatch
    loss (``losses.policy_loss``); a form with steps of its own (``own_steps``) returns 0 there
    and runs ``after_ppo`` after PPO's updates, with a state of its own (``init_state``)."""

    name: ClassVar[str]
    needs_old_logprob: ClassVar[bool] = False  # pi_old's likelihood of the rows (AuxBatch.log_prob)
    own_steps: ClassVar[bool] = False

    def term(self, aux: AuxBatch, logp: jax.Array, clip_eps) -> jax.Array | None:
        """The rows' loss term (None: not computable for these rows, e.g. no pi_old)."""
        raise NotImplementedError

    def init_state(self, ptx, policy_params) -> Any:
        return None

    def after_ppo(self, steps: SeparateSteps, state):
        """(policy params, state, metrics) after this form's own steps."""
        raise NotImplementedError


SELECTIONS: dict[str, Selection] = {}
WEIGHTS: dict[str, Weight] = {}
FORMS: dict[str, UpdateForm] = {}


def _registrar(registry: dict, kind: type):
    def register(cls):
        if not (isinstance(cls, type) and issubclass(cls, kind)):
            raise TypeError(f"{cls!r} is not a {kind.__name__} subclass")
        if registry.get(cls.name, None) is not None and type(registry[cls.name]) is not cls:
            raise ValueError(f"a {kind.__name__} named {cls.name!r} is already registered")
        registry[cls.name] = cls()
        return cls

    return register


selection, weight, form = (_registrar(SELECTIONS, Selection), _registrar(WEIGHTS, Weight),
                           _registrar(FORMS, UpdateForm))  # fmt: skip


# ----- selections ---------------------------------------------------------------------------
def kmeans_draw_key(key: jax.Array) -> jax.Array:
    """The key K-means's selection draws its demo frames with (``kmeans.select_dp``)."""
    return jax.random.split(key, 4)[3]


class EveryFrame(Selection):
    """Every active sampled frame counts (no filter). ``draw_key`` picks the key the frames
    are drawn with from the epoch's: K-means's (``none`` draws exactly the frames K-means would
    filter) or the key itself (bc_aux's and DAPG's draw)."""

    name = "none"

    def __init__(self, draw_key=kmeans_draw_key):
        self.draw_key = draw_key

    def __call__(self, cfg, networks, ctx, capacity):
        d = sample_frames(self.draw_key(ctx.key), cfg, ctx.demos, capacity)
        mask, n_active = active_rows(ctx.ratio, ctx.e_obs.shape[0], capacity)
        return Selected(frames=d, active=mask, n_active=n_active, mask=mask)


SELECTIONS["none"] = EveryFrame()


# ----- weights -------------------------------------------------------------------------------
def _broadcast(x, capacity: int) -> jax.Array:
    return jnp.broadcast_to(jnp.asarray(x, jnp.float32), (capacity,))


@weight
class Constant(Weight):
    """c = lfd.advantage_constant for every frame."""

    name = "constant"

    def __call__(self, cfg, networks, ctx, sel):
        c = knob(cfg, ctx.hparams, "lfd.advantage_constant")
        return _broadcast(c, sel.mask.shape[0]), {}


@weight
class TD(Weight):
    """The frame's one-step TD error under the critic, standardised with E's own (same
    critic): > 0 means better than the agent's average transition."""

    name = "td"

    def __call__(self, cfg, networks, ctx, sel):
        d = sel.frames
        v = networks.value_apply(ctx.value_params, ctx.normalizer, d.obs)
        v_next = networks.value_apply(ctx.value_params, ctx.normalizer, d.next_obs)
        td = td_error(d.reward * ctx.reward_scaling, v, v_next, d.terminated, ctx.gamma)
        return _broadcast((td - jnp.mean(ctx.e_td)) / (jnp.std(ctx.e_td) + 1e-8), td.shape[0]), {}


@weight
class TDPositive(TD):
    """max(td, 0): only frames better than the agent's average pull (a Q-filter)."""

    name = "td_positive"

    def __call__(self, cfg, networks, ctx, sel):
        w, _ = super().__call__(cfg, networks, ctx, sel)
        return jnp.maximum(w, 0.0), {}


@weight
class Decayed(Weight):
    """c decay^k at epoch k (c = lfd.advantage_constant)."""

    name = "decayed"

    def __call__(self, cfg, networks, ctx, sel):
        hp, k = ctx.hparams, ctx.epoch.astype(jnp.float32)
        w = knob(cfg, hp, "lfd.advantage_constant") * knob(cfg, hp, "lfd.decay") ** k
        return _broadcast(w, sel.mask.shape[0]), {}


@weight
class Adaptive(Weight):
    """c min(1, z^2), z^2 the held-out frames' mismatch (``holdout_mismatch``): the term fades
    as the policy reproduces demonstrations it never trained on."""

    name = "adaptive"

    def __call__(self, cfg, networks, ctx, sel):
        z2 = holdout_mismatch(cfg, networks, ctx.policy_params, ctx.normalizer, ctx.demos,
                              ctx.hparams)  # fmt: skip
        c = knob(cfg, ctx.hparams, "lfd.advantage_constant")
        return _broadcast(c * jnp.minimum(z2, 1.0), sel.mask.shape[0]), {}


# ----- update forms --------------------------------------------------------------------------
def _count(aux: AuxBatch) -> jax.Array:
    return jnp.maximum(jnp.sum(aux.mask), 1.0)


@form
class Unclipped(UpdateForm):
    """Inside PPO's loss: -(1/|rows|) sum w log pi(a|s) (eq. 5 when w = A)."""

    name = "unclipped"

    def term(self, aux, logp, clip_eps):
        return -jnp.sum(aux.mask * aux.weight * logp) / _count(aux)


@form
class Clipped(UpdateForm):
    """Inside PPO's loss: its clipped surrogate on the rows, -(1/|rows|) sum min(r w,
    clip(r, 1 -+ eps) w), r = pi / pi_old; its gradient at r = 1 is the unclipped one's."""

    name = "clipped"
    needs_old_logprob = True

    def term(self, aux, logp, clip_eps):
        if aux.log_prob is None:
            return None
        r = jnp.exp(logp - aux.log_prob)
        surr = jnp.minimum(r * aux.weight, jnp.clip(r, 1 - clip_eps, 1 + clip_eps) * aux.weight)
        return -jnp.sum(aux.mask * surr) / _count(aux)


@dataclasses.dataclass(frozen=True)
class SeparateSteps:
    """What a form's own steps after PPO's see: the post-PPO policy, PPO's policy optimiser,
    E, the epoch's rows, the passes' keys and minibatch split, the term's coefficient, the KL
    limit (None: no early stop) and whether this run uses the form (traced when swept)."""

    networks: Any
    policy_params: Any
    ptx: Any
    normalizer: Any
    batch: Any  # losses.PPOBatch of E
    rows: AuxBatch
    keys: jax.Array  # [update_epochs] PPO's pass keys
    split: Any  # (tree, key) -> [num_minibatches, ...] shuffled minibatches
    coef: jax.Array | float
    kl_limit: jax.Array | None
    on: jax.Array | bool


@form
class Separate(UpdateForm):
    """Steps of their own after PPO's: as many passes of D_p-only steps of the unclipped term,
    with an Adam state of their own and a KL budget (KL on E from the post-PPO policy). A step
    with no counted row, and runs of another form, change nothing (no Adam momentum step
    without a demo gradient)."""

    name = "separate"
    own_steps = True

    def term(self, aux, logp, clip_eps):
        return jnp.zeros(())

    def init_state(self, ptx, policy_params):
        return ptx.init(policy_params)

    def after_ppo(self, s: SeparateSteps, state):
        net, norm, batch = s.networks, s.normalizer, s.batch
        mean, log_std = net.dist_params(s.policy_params, norm, batch.obs)
        logp_ref = net.raw_log_prob(batch.raw_action, mean, log_std)

        def loss(p, rows):
            m, sd = net.dist_params(p, norm, rows.obs)
            return s.coef * Unclipped().term(rows, net.raw_log_prob(rows.raw_action, m, sd), 0.0)

        def step(carry, rows):
            p, o, stopped = carry
            if s.kl_limit is not None:
                m, sd = net.dist_params(p, norm, batch.obs)
                kl = losses.approx_kl(net.raw_log_prob(batch.raw_action, m, sd) - logp_ref)
                stopped = stopped | (kl > s.kl_limit)
            upd, new_o = s.ptx.update(jax.grad(loss)(p, rows), o, p)
            new_p = optax.apply_updates(p, upd)
            keep = stopped | jnp.logical_not(s.on) | (jnp.sum(rows.mask) == 0)
            new_p, new_o = keep_where(keep, (p, o), (new_p, new_o))
            return (new_p, new_o, stopped), 1.0 - keep.astype(jnp.float32)

        def one_pass(carry, k):
            return jax.lax.scan(step, carry, s.split(s.rows, jax.random.fold_in(k, 1)))

        (pp, state, _), upd = jax.lax.scan(one_pass, (s.policy_params, state, jnp.array(False)),
                                           s.keys)  # fmt: skip
        return pp, state, {"lfd/separate_updates": jnp.sum(upd)}


def weighted_loglik(aux: AuxBatch, logp: jax.Array, mode, clip_eps) -> tuple[jax.Array, jax.Array]:
    """The rows' loss term in the built-in form ``mode`` (``lfd.term``: a name or a traced
    index into ``TERMS``) and the mean log-prob over the counted rows. Masked rows do not count;
    with none the term is exactly 0."""
    return _form_term(FORMS, TERMS, aux, logp, mode, clip_eps)


def _form_term(parts: dict, options, aux, logp, mode, clip_eps):
    names = [mode] if isinstance(mode, str) else options
    terms = {n: t for n in names if (t := parts[n].term(aux, logp, clip_eps)) is not None}
    return select_mode(mode, tuple(options), terms), jnp.sum(aux.mask * logp) / _count(aux)


# ----- methods -------------------------------------------------------------------------------
class Guidance:
    """A demonstration method. ``batch`` builds the epoch's demo rows (called only when
    ``uses_batch``); the ``form`` slot says how they move the policy; ``pretrains`` says whether
    ``pretrain`` runs before the first epoch. ``config_class``: the method's settings (an
    ``LfDConfig`` subclass adding its own fields; ``sweepable`` ones may vary per run). Every
    array shape is static; swept settings arrive traced in ``hparams``."""

    name: ClassVar[str]
    label: ClassVar[str]  # the method's name in tables, curves and the run log
    uses_batch: ClassVar[bool] = True  # False: no demo rows in any epoch (plain PPO after init)
    config_class: ClassVar[type] = LfDConfig
    form: ClassVar[UpdateForm | str] = "lfd.term"

    def __init__(self, cfg, networks, capacity: int, values_of=None):
        self.cfg, self.networks, self.capacity = cfg, networks, capacity
        self._values_of = values_of

    def values_of(self, key: str) -> set:
        """Static: the values setting ``key`` takes over the runs (this config's own alone
        unless the trainer says)."""
        if self._values_of is not None:
            return self._values_of(key)
        return {knob(self.cfg, None, key)}

    def options_of(self, key: str) -> tuple[str, ...]:
        return tuple(sweepable_fields(type(self.cfg), "lfd")[key].metadata["options"])

    def _slot(self, slot, registry: dict, hp: dict | None):
        """(mode: a name or a traced index, options, {name: part} of the parts runs use)."""
        if not isinstance(slot, str):
            return slot.name, (slot.name,), {slot.name: slot}
        mode, options = knob(self.cfg, hp, slot), self.options_of(slot)
        if isinstance(mode, str):
            return mode, options, {mode: registry[mode]}
        used = set(options) if self._values_of is None else self.values_of(slot)
        return mode, options, {n: registry[n] for n in options if n in used}

    def pretrains(self) -> bool:
        return self.cfg.bc_pretrain

    def pretrain(self, key, policy_params, normalizer, demos: DemoFrames, hp: dict):
        """Behaviour cloning before the first epoch: (policy params, normaliser, BC losses)."""
        from demoppo_jax.guidance.bc import behaviour_cloning

        return behaviour_cloning(key, self.cfg, self.networks, policy_params, normalizer, demos, hp)

    def batch(self, ctx: EpochContext) -> tuple[AuxBatch, dict[str, jax.Array]]:
        raise NotImplementedError

    # the update form
    def form_mode(self, hp: dict | None):
        """This run's form: a name, or a traced index when the form's setting is swept."""
        return self._slot(self.form, FORMS, hp)[0]

    def forms(self) -> dict[str, UpdateForm]:
        """Static: the forms the runs use."""
        if not isinstance(self.form, str):
            return {self.form.name: self.form}
        used = self.values_of(self.form)
        return {n: FORMS[n] for n in self.options_of(self.form) if n in used}

    @property
    def needs_old_logprob(self) -> bool:
        return any(f.needs_old_logprob for f in self.forms().values())

    def term(self, aux: AuxBatch, logp: jax.Array, form, clip_eps):
        """(loss term, mean log-prob of the counted rows) of the policy's ``logp`` of them,
        in form ``form`` (``form_mode``)."""
        if not isinstance(self.form, str):
            return self.form.term(aux, logp, clip_eps), jnp.sum(aux.mask * logp) / _count(aux)
        return _form_term(FORMS, self.options_of(self.form), aux, logp, form, clip_eps)

    def init_state(self, ptx, policy_params) -> dict:
        """The method's part of ``TrainingState.guidance``: each own-steps form's state."""
        return {n: f.init_state(ptx, policy_params) for n, f in self.forms().items()
                if f.own_steps}  # fmt: skip

    def after_ppo(self, steps: SeparateSteps, state: dict, form) -> tuple[Any, dict, dict]:
        """Each own-steps form the runs use, on the runs that use it (``form``: this run's)."""
        pp, state, metrics = steps.policy_params, dict(state), {}
        for n, f in self.forms().items():
            if not f.own_steps:
                continue
            on = True if isinstance(form, str) else form == self._index(n)
            pp, state[n], m = f.after_ppo(dataclasses.replace(steps, policy_params=pp, on=on),
                                          state[n])  # fmt: skip
            metrics.update(m)
        return pp, state, metrics

    def _index(self, name: str) -> int:
        return self.options_of(self.form).index(name) if isinstance(self.form, str) else 0


class Composition(Guidance):
    """A method from one ``Selection``, one ``Weight`` and one ``UpdateForm`` (module
    docstring). Logs lfd/ratio, lfd/sampled, lfd/selected, lfd/selected_frac and
    lfd/dp_advantage (the counted rows' mean weight) beside its parts' own metrics; on a
    mixed dataset also lfd/selected_frac_bad and lfd/selected_frac_good (the share of the
    sampled frames of bad / of expert episodes that count)."""

    selection: ClassVar[Selection | str] = "lfd.selection"
    weight: ClassVar[Weight | str] = "lfd.advantage"

    def batch(self, ctx: EpochContext):
        cfg, net, hp, cap = self.cfg, self.networks, ctx.hparams, self.capacity
        mode, options, parts = self._slot(self.selection, SELECTIONS, hp)
        picked = {n: p(cfg, net, ctx, cap) for n, p in parts.items()}
        mask = select_mode(mode, options, {n: s.mask for n, s in picked.items()})
        metrics = {"lfd/ratio": ctx.ratio}
        for s in picked.values():
            metrics.update(s.metrics)
        sel = next(iter(picked.values())).replace(mask=mask)
        n_sel = jnp.sum(mask)
        mode, options, parts = self._slot(self.weight, WEIGHTS, hp)
        weighed = {n: p(cfg, net, ctx, sel) for n, p in parts.items()}
        w = select_mode(mode, options, {n: x for n, (x, _) in weighed.items()})
        w = jax.lax.stop_gradient(w)
        metrics.update({
            "lfd/sampled": sel.n_active,
            "lfd/selected": n_sel,
            "lfd/selected_frac": n_sel / jnp.maximum(sel.n_active, 1.0),
            "lfd/dp_advantage": jnp.sum(mask * w) / jnp.maximum(n_sel, 1.0),
        })  # fmt: skip
        if sel.frames.bad is not None:
            for name, b in (("bad", sel.frames.bad), ("good", 1.0 - sel.frames.bad)):
                n = jnp.sum(sel.active * b)  # NaN when none of them was sampled
                metrics[f"lfd/selected_frac_{name}"] = jnp.where(
                    n > 0, jnp.sum(mask * b) / jnp.maximum(n, 1.0), jnp.nan)
        for _, m in weighed.values():
            metrics.update(m)
        raw = demo_target(cfg, net, sel.frames.action, hp)  # selected on the recorded actions
        return AuxBatch(obs=sel.frames.obs, raw_action=raw, weight=w, mask=mask), metrics
