"""One run's PPO: the named ``TrainingState`` and the pure epoch (Brax ``training_step``).

An epoch collects a rollout (``collect``), updates the normaliser and computes GAE
(``prepare``), asks the guidance method for its demo rows (``demo_batch``) and runs the SGD
passes (``_sgd``). Every function here is pure and sees one run; ``programs`` starts the runs,
scans their epochs and compiles them.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any

import jax
import jax.numpy as jnp
import optax
from brax.training.acme import running_statistics
from flax import struct
from jax.sharding import Mesh, NamedSharding, PartitionSpec

from demoppo_jax import acting, guidance, losses
from demoppo_jax.config import TrainConfig
from demoppo_jax.gae import compute_gae, td_error
from demoppo_jax.guidance.base import (
    DemoFrames,
    EpochContext,
    holdout_logprob,
    knob,
    scheduled_ratio,
)
from demoppo_jax.guidance.parts import SeparateSteps
from demoppo_jax.utils import keep_where


@struct.dataclass
class TrainingState:
    """Everything a run needs to continue; checkpointed whole."""

    policy_params: Any
    value_params: Any
    policy_opt_state: Any
    value_opt_state: Any
    normalizer: running_statistics.RunningStatisticsState
    env_state: Any  # batched brax State of the training envs
    key: jax.Array
    epoch: jax.Array  # int32 epochs completed
    lfd_ratio: jax.Array  # [] this run's base demonstration ratio (vmappable sweep axis)
    # this run's other swept settings {"lfd.coef": [], ...} (categorical ones as an index)
    hparams: dict = struct.field(default_factory=dict)
    # the guidance method's own state: {form name: its state} of forms with steps of their own
    # (the separate form's Adam state), "bc_loss": [2] first and last BC pre-training loss
    guidance: dict = struct.field(default_factory=dict)


def _flat(x: jax.Array) -> jax.Array:
    """[T, B, ...] -> [T*B, ...]."""
    return x.reshape((-1,) + x.shape[2:])


def env_metrics(traj) -> dict:
    """``env/<name>``: the mean of each of the env's own metrics over the epoch's env steps,
    diverged steps left out (a per-step rate or level; × the episode length for per-episode
    totals, e.g. JAKA's ``env/pressed`` is the share of steps with the button pressed)."""
    ok = 1.0 - traj.diverged
    n = jnp.maximum(jnp.sum(ok), 1.0)
    return {
        f"env/{k}": jnp.sum(jnp.where(ok > 0, v.astype(jnp.float32), 0.0)) / n
        for k, v in traj.metrics.items()
        if v.shape == ok.shape  # per-env scalars only
    }


def _finite(tree) -> jax.Array:
    leaves = [
        jnp.all(jnp.isfinite(x))
        for x in jax.tree.leaves(tree)
        if jnp.issubdtype(x.dtype, jnp.inexact)
    ]
    return jnp.all(jnp.stack(leaves)) if leaves else jnp.array(True)


def _optimizer(lr: float | jax.Array, max_grad_norm: float):
    # a traced (swept) step size enters as a constant schedule: same arithmetic as a float
    tx = optax.adam(lr if isinstance(lr, float) else (lambda _: lr))
    return optax.chain(optax.clip_by_global_norm(max_grad_norm), tx) if max_grad_norm > 0 else tx


@dataclasses.dataclass(frozen=True)
class PPO:
    """One run's epoch and its stages, pure functions of its ``TrainingState``."""

    config: TrainConfig
    env: Any  # batched envs.TrainingEnv
    networks: Any
    demos: DemoFrames | None
    dp_capacity: int
    mesh: Mesh | None  # with num_devices > 1: the envs are sharded over its "data" axis
    guidance: guidance.Guidance

    @property
    def _own_steps(self) -> bool:
        """Static: do some runs take demo steps of their own (the separate form)?"""
        return self._aux_rows and any(f.own_steps for f in self.guidance.forms().values())

    @property
    def _aux_rows(self) -> bool:
        """Static: does the method put demo rows into the epochs' losses?"""
        return self.demos is not None and self.guidance.uses_batch

    def _optimizers(self, hp):
        c = self.config.ppo
        p_lr, v_lr = knob(c, hp, "ppo.policy_lr"), knob(c, hp, "ppo.value_lr")
        return _optimizer(p_lr, c.max_grad_norm), _optimizer(v_lr, c.max_grad_norm)

    def _knob(self, ts: TrainingState, key: str):
        """Setting ``key`` of this run: traced when swept, else the config's static value."""
        return knob(getattr(self.config, key.split(".")[0]), ts.hparams, key)

    def values_of(self, key: str) -> set:
        """Static: the values setting ``key`` takes over the runs."""
        return self.config.values_over_runs(key)

    def epoch(self, ts: TrainingState, demos: DemoFrames | None = None, pool=None):
        """One PPO(+LfD) epoch of one run. Returns (new state, metrics dict of scalars).
        ``pool``: the epoch's reset-pool refresh, computed elsewhere (``chunk_pools``)."""
        key, k_roll, k_lfd, k_sgd = jax.random.split(ts.key, 4)
        # named scopes tag the HLO ops of each stage (bench/profile.py sums GPU time by them)
        with jax.named_scope("collect"):
            env_state, traj = self.collect(ts, k_roll, pool)
        with jax.named_scope("prepare"):
            normalizer, batch, aux = self.prepare(ts, traj)
        with jax.named_scope("demo_batch"):
            dp, metrics = self.demo_batch(ts, normalizer, batch, traj, aux, demos, k_lfd)
        log_std, values = aux["log_std"], aux["values"]

        # SGD: update_epochs passes x num_minibatches steps, policy steps masked after KL stop
        with jax.named_scope("sgd"):
            (pp, vp, popt, vopt, stopped, gstate), sgd_metrics = self._sgd(
                ts, normalizer, batch, dp, k_sgd
            )

        # METRICS
        if "bc_loss" in ts.guidance:
            bc = ts.guidance["bc_loss"]
            metrics["lfd/bc_loss_start"], metrics["lfd/bc_loss_end"] = bc[0], bc[1]
        if demos is not None:
            metrics["lfd/holdout_logprob"] = holdout_logprob(
                self.config.lfd, self.networks, pp, normalizer, demos, ts.hparams
            )
        n_done = jnp.sum(traj.done)
        metrics.update({k: jnp.mean(v) for k, v in sgd_metrics.items() if k != "train/updated"})
        metrics.update(
            {
                "train/policy_updates": jnp.sum(sgd_metrics["train/updated"]),
                "train/kl_stopped": stopped.astype(jnp.float32),
                "train/approx_kl_last": sgd_metrics["train/approx_kl"][-1],
                "train/episodes": n_done,
                "train/episode_return": jnp.where(
                    n_done > 0, jnp.sum(traj.done * traj.episode_return) / n_done, jnp.nan
                ),
                "train/episode_length": jnp.where(
                    n_done > 0, jnp.sum(traj.done * traj.episode_length) / n_done, jnp.nan
                ),
                "train/reward_mean": jnp.mean(traj.reward),
                "train/value_mean": jnp.mean(values),
                "train/log_std_mean": jnp.mean(log_std),
                "health/finite_params": _finite((pp, vp)).astype(jnp.float32),
                "health/finite_loss": jnp.isfinite(
                    metrics["train/policy_loss"] + metrics["train/value_loss"]
                ).astype(jnp.float32),
                "health/finite_obs": _finite(traj.obs).astype(jnp.float32),
                "health/diverged_steps": jnp.sum(traj.diverged),  # env steps reset as diverged
                **env_metrics(traj),
            }
        )
        new = ts.replace(
            policy_params=pp,
            value_params=vp,
            policy_opt_state=popt,
            value_opt_state=vopt,
            guidance=gstate,
            normalizer=normalizer,
            env_state=env_state,
            key=key,
            epoch=ts.epoch + 1,
        )
        return new, metrics

    # --- the stages of an epoch (separate methods so bench/throughput.py can time each) ----
    def collect(self, ts: TrainingState, key: jax.Array, pool=None):
        """Rollout of ``unroll_length`` steps of every env: (env state, trajectory [T, B])."""
        env_state, traj = acting.unroll(
            self.env, self.networks, ts.policy_params, ts.normalizer, ts.env_state, key,
            self.config.ppo.unroll_length, pool,
        )  # fmt: skip
        return self._constrain_envs(env_state), traj

    def prepare(self, ts: TrainingState, traj):
        """Normaliser update, pi_old and V under it, GAE: (normaliser, PPOBatch, aux arrays)."""
        cfg, net = self.config.ppo, self.networks
        normalizer = ts.normalizer
        if cfg.normalize_observations:
            normalizer = running_statistics.update(normalizer, traj.obs)
        mean, log_std = net.dist_params(ts.policy_params, normalizer, traj.obs)
        logp_old = net.raw_log_prob(traj.raw_action, mean, log_std)
        values = net.value_apply(ts.value_params, normalizer, traj.obs)
        next_values = net.value_apply(ts.value_params, normalizer, traj.next_obs)
        rewards = traj.reward * self._knob(ts, "ppo.reward_scaling")
        adv, target = compute_gae(
            rewards, values, next_values, traj.termination, traj.done,
            self._knob(ts, "ppo.gamma"), self._knob(ts, "ppo.gae_lambda"),
        )  # fmt: skip
        if cfg.normalize_advantages:
            adv = (adv - jnp.mean(adv)) / (jnp.std(adv) + 1e-8)
        batch = losses.PPOBatch(
            obs=_flat(traj.obs),
            raw_action=_flat(traj.raw_action),
            log_prob=_flat(logp_old),
            advantage=_flat(adv),
            target=_flat(target),
        )
        aux = {"values": values, "next_values": next_values, "rewards": rewards, "log_std": log_std}
        return normalizer, batch, aux

    def demo_batch(self, ts: TrainingState, normalizer, batch, traj, aux, demos, key):
        """The guidance method's demo rows of this epoch: (AuxBatch or None, LfD metrics)."""
        if demos is None or not self._aux_rows:
            return None, {}
        gamma = self._knob(ts, "ppo.gamma")
        ctx = EpochContext(
            key=key, epoch=ts.epoch,
            ratio=scheduled_ratio(self.config.lfd, ts.lfd_ratio, ts.epoch, ts.hparams),
            e_obs=batch.obs, e_action=_flat(traj.action), e_advantage=batch.advantage,
            e_td=_flat(td_error(aux["rewards"], aux["values"], aux["next_values"],
                                traj.termination, gamma)),
            policy_params=ts.policy_params, value_params=ts.value_params, normalizer=normalizer,
            demos=demos, gamma=gamma, reward_scaling=self._knob(ts, "ppo.reward_scaling"),
            hparams=ts.hparams,
        )  # fmt: skip
        dp, metrics = self.guidance.batch(ctx)
        if self.guidance.needs_old_logprob:  # pi_old's likelihood of the demo actions
            mean, log_std = self.networks.dist_params(ts.policy_params, normalizer, dp.obs)
            dp = dp.replace(log_prob=self.networks.raw_log_prob(dp.raw_action, mean, log_std))
        return dp, metrics

    def _sgd(self, ts: TrainingState, normalizer, batch: losses.PPOBatch, dp, key):
        cfg, net = self.config.ppo, self.networks
        ptx, vtx = self._optimizers(ts.hparams)
        n_mb = cfg.num_minibatches
        clip_eps, form = self._knob(ts, "ppo.clip_eps"), self.guidance.form_mode(ts.hparams)
        lfd_coef = self._knob(ts, "lfd.coef")
        p_loss = functools.partial(
            losses.policy_loss, networks=net, clip_eps=clip_eps,
            entropy_coef=self._knob(ts, "ppo.entropy_coef"), lfd_coef=lfd_coef, lfd_form=form,
            aux_term=self.guidance.term,
        )  # fmt: skip
        v_loss = functools.partial(losses.value_loss, networks=net)
        # static: without early stopping in any run no masking work is traced
        kl_stop = max(self.values_of("ppo.target_kl")) > 0
        target_kl = self._knob(ts, "ppo.target_kl")
        kl_limit = jnp.where(target_kl > 0, 1.5 * target_kl, jnp.inf) if kl_stop else None

        def minibatch_step(carry, data):
            pp, vp, popt, vopt, stopped = carry
            mb, dp_mb = data
            with jax.named_scope("policy_grad"):
                (_, pm), pg = jax.value_and_grad(p_loss, has_aux=True)(pp, normalizer, mb, dp_mb)
            with jax.named_scope("policy_adam"):
                upd, new_popt = ptx.update(pg, popt, pp)
                new_pp = optax.apply_updates(pp, upd)
            if kl_stop:
                stopped = stopped | (pm["train/approx_kl"] > kl_limit)
                new_pp, new_popt = keep_where(stopped, (pp, popt), (new_pp, new_popt))
            pp, popt = new_pp, new_popt
            with jax.named_scope("value_grad"):
                (_, vm), vg = jax.value_and_grad(v_loss, has_aux=True)(vp, normalizer, mb)
            with jax.named_scope("value_adam"):
                upd, vopt = vtx.update(vg, vopt, vp)
                vp = optax.apply_updates(vp, upd)
            return (pp, vp, popt, vopt, stopped), {**pm, **vm, "train/updated": 1.0 - stopped}

        def split(tree, k):
            if n_mb == 1:
                return jax.tree.map(lambda x: x[None], tree)
            n = jax.tree.leaves(tree)[0].shape[0]
            perm = jax.random.permutation(k, n)
            return jax.tree.map(lambda x: x[perm].reshape((n_mb, n // n_mb) + x.shape[1:]), tree)

        def one_pass(carry, k):
            kb, kd = jax.random.split(k)
            with jax.named_scope("shuffle"):
                data = (split(batch, kb), None if dp is None else split(dp, kd))
            return jax.lax.scan(minibatch_step, carry, data)

        carry = (ts.policy_params, ts.value_params, ts.policy_opt_state, ts.value_opt_state,
                 jnp.array(False))  # fmt: skip
        keys = jax.random.split(key, cfg.update_epochs)
        carry, metrics = jax.lax.scan(one_pass, carry, keys)
        metrics = jax.tree.map(lambda x: x.reshape(-1), metrics)
        gstate = ts.guidance
        if dp is not None and self._own_steps:
            pp, vp, popt, vopt, stopped = carry
            steps = SeparateSteps(networks=net, policy_params=pp, ptx=ptx, normalizer=normalizer,
                                  batch=batch, rows=dp, keys=keys, split=split, coef=lfd_coef,
                                  kl_limit=kl_limit, on=True)  # fmt: skip
            with jax.named_scope("dp_separate"):
                pp, gstate, own = self.guidance.after_ppo(steps, gstate, form)
            carry = (pp, vp, popt, vopt, stopped)
            metrics.update(own)
        return carry + (gstate,), metrics

    def _constrain_envs(self, env_state):
        if self.mesh is None:
            return env_state
        spec = NamedSharding(self.mesh, PartitionSpec("data"))
        return jax.tree.map(lambda x: jax.lax.with_sharding_constraint(x, spec), env_state)
