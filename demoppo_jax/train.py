"""The trainer: a pure ``make_train(config)`` factory (PureJaxRL / Brax style).

One *epoch* (rollout scan, normaliser update, GAE, the guidance method's demo rows — the
paper's K-means D_p selection by default — every SGD iteration) is one traced function;
``epochs_per_chunk`` epochs run in a ``lax.scan`` chunk, vmapped over runs (seeds x swept
settings) and jitted once. The host loop in ``experiments/`` evaluates, logs and checkpoints
between chunks.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
import optax
from brax.training.acme import running_statistics
from flax import struct
from jax.sharding import Mesh, NamedSharding, PartitionSpec

from demoppo_jax import acting, executables, guidance, losses
from demoppo_jax import envs as envs_registry
from demoppo_jax.config import CATEGORICAL, TrainConfig
from demoppo_jax.envs.wrappers import compiler_options, known_options, strong
from demoppo_jax.gae import compute_gae, td_error
from demoppo_jax.guidance.base import (
    DemoFrames,
    EpochContext,
    holdout_logprob,
    knob,
    max_demo_frames,
    scheduled_ratio,
)
from demoppo_jax.networks import make_networks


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
    dp_opt_state: Any = None  # Adam state of the lfd.term=separate D_p steps (else None)
    bc_loss: jax.Array | None = None  # [2] first and last BC pre-training loss (else None)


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


def _keep_where(cond: jax.Array, old, new):
    """``old`` where ``cond`` (a masked update), else ``new``; leaf by leaf."""
    return jax.tree.map(lambda o, n: jnp.where(cond, o, n), old, new)


# CPU compile options for programs that run once (a plain init) or a few times per chunk for a
# few milliseconds (the MJX reset): a start waits for their compile, not their run (hopper's
# reset of 10 x 4 envs: 18.6 s -> 5.3 s to compile, 5 -> 22 ms to run; bench/reset_compile.py)
CHEAP_CPU_COMPILE = {"xla_cpu_use_fusion_emitters": False, "xla_backend_optimization_level": 0}
# the most a chunk's reset pools may take when computed outside its program (Trainer.chunk)
POOL_BYTES = 256 << 20


def _cheap_compile() -> dict | None:
    return known_options(CHEAP_CPU_COMPILE) if jax.default_backend() == "cpu" else None


def _jit_pair(fn, options: dict | None, **jit_kw):
    """(jit(fn) compiled with ``options``, the plain jit for nested calls, where compile options
    cannot go; None when there are no options: two equal jits would share one cache)."""
    jitted = jax.jit(fn, compiler_options=options, **jit_kw)
    return jitted, (None if not options else jax.jit(fn, **jit_kw))


def _optimizer(lr: float | jax.Array, max_grad_norm: float):
    # a traced (swept) step size enters as a constant schedule: same arithmetic as a float
    tx = optax.adam(lr if isinstance(lr, float) else (lambda _: lr))
    return optax.chain(optax.clip_by_global_norm(max_grad_norm), tx) if max_grad_norm > 0 else tx


@dataclasses.dataclass(frozen=True)
class Trainer:
    """What ``make_train`` returns. All callables are pure; the jitted ones are cached here."""

    config: TrainConfig
    env: Any  # batched envs.TrainingEnv
    networks: Any
    demos: DemoFrames | None
    dp_capacity: int
    mesh: Mesh | None
    guidance: guidance.Guidance

    # ----- pure, single-run functions ---------------------------------------------------
    def init(self, key: jax.Array, lfd_ratio: float | jax.Array | None = None, hparams=None,
             initial=None) -> TrainingState:  # fmt: skip
        """One run's state; ``hparams``: its swept settings (default: grid point 0's);
        ``initial``: its envs' ``initial_states(env_keys(key))``, computed elsewhere."""
        env_state = self.env.reset(self.env_keys(key), initial)
        key, k_net, _ = jax.random.split(key, 3)
        pp, vp = self.networks.init(k_net)
        if hparams is None:
            hparams = {k: v[0] for k, v in self.run_hparams().items()}
        ptx, vtx = self._optimizers(hparams)
        ratio = self.config.lfd.ratio if lfd_ratio is None else lfd_ratio
        return TrainingState(
            policy_params=pp,
            value_params=vp,
            policy_opt_state=ptx.init(pp),
            value_opt_state=vtx.init(vp),
            normalizer=self.networks.init_normalizer(),
            env_state=env_state,
            key=key,
            epoch=jnp.zeros((), jnp.int32),
            lfd_ratio=jnp.asarray(ratio, jnp.float32),
            hparams=hparams,
            dp_opt_state=ptx.init(pp) if self._separate else None,
        )

    def env_keys(self, key: jax.Array) -> jax.Array:
        """The [num_envs, 2] reset keys of the run whose key is ``key``."""
        return jax.random.split(jax.random.split(key, 3)[2], self.config.ppo.num_envs)

    @property
    def _separate(self) -> bool:
        """Static: do some runs take separate D_p steps (lfd.term=separate with demo rows)?"""
        return self._aux_rows and "separate" in self.values_of("lfd.term")

    @property
    def _aux_rows(self) -> bool:
        """Static: does the method put demo rows into the epochs' losses?"""
        return self.demos is not None and self.guidance.uses_batch

    def pretrain(self, ts: TrainingState, demos: DemoFrames | None) -> TrainingState:
        """The method's pre-training before the first epoch (behaviour cloning), in runs whose
        ratio is > 0; a state as ``init`` made it otherwise."""
        if demos is None or not self.guidance.pretrains():
            return ts
        key, k_bc = jax.random.split(ts.key)
        pp, norm, bc = self.guidance.pretrain(k_bc, ts.policy_params, ts.normalizer, demos,
                                              ts.hparams)  # fmt: skip
        ptx, _ = self._optimizers(ts.hparams)
        new = ts.replace(policy_params=pp, normalizer=norm, policy_opt_state=ptx.init(pp),
                         key=key, bc_loss=bc)  # fmt: skip
        old = ts.replace(bc_loss=jnp.full((2,), jnp.nan, jnp.float32))
        return _keep_where(ts.lfd_ratio <= 0, old, new)

    def _optimizers(self, hp):
        c = self.config.ppo
        p_lr, v_lr = knob(c, hp, "ppo.policy_lr"), knob(c, hp, "ppo.value_lr")
        return _optimizer(p_lr, c.max_grad_norm), _optimizer(v_lr, c.max_grad_norm)

    def _knob(self, ts: TrainingState, key: str):
        """Setting ``key`` of this run: traced when swept, else the config's static value."""
        return knob(getattr(self.config, key.split(".")[0]), ts.hparams, key)

    def values_of(self, key: str) -> set:
        """Static: the values setting ``key`` takes over the runs."""
        group, name = key.split(".")
        return {getattr(getattr(self.config.at(g), group), name) for g in self.config.grid}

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
            (pp, vp, popt, vopt, stopped, dpopt), sgd_metrics = self._sgd(
                ts, normalizer, batch, dp, k_sgd
            )

        # METRICS
        if ts.bc_loss is not None:
            metrics["lfd/bc_loss_start"], metrics["lfd/bc_loss_end"] = ts.bc_loss[0], ts.bc_loss[1]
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
            dp_opt_state=dpopt,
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
        if "clipped" in self.values_of("lfd.term"):  # pi_old's likelihood of the demo actions
            mean, log_std = self.networks.dist_params(ts.policy_params, normalizer, dp.obs)
            dp = dp.replace(log_prob=self.networks.raw_log_prob(dp.raw_action, mean, log_std))
        return dp, metrics

    def _sgd(self, ts: TrainingState, normalizer, batch: losses.PPOBatch, dp, key):
        cfg, net = self.config.ppo, self.networks
        ptx, vtx = self._optimizers(ts.hparams)
        n_mb = cfg.num_minibatches
        clip_eps, form = self._knob(ts, "ppo.clip_eps"), self._knob(ts, "lfd.term")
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
                new_pp, new_popt = _keep_where(stopped, (pp, popt), (new_pp, new_popt))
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
        dpopt = ts.dp_opt_state
        if dp is not None and self._separate:
            pp, vp, popt, vopt, stopped = carry
            with jax.named_scope("dp_separate"):
                pp, dpopt, n_upd = self._separate_dp_steps(
                    pp, dpopt, ptx, normalizer, batch, dp, keys, split, lfd_coef,
                    kl_limit, form,
                )  # fmt: skip
            carry = (pp, vp, popt, vopt, stopped)
            metrics["lfd/separate_updates"] = n_upd
        return carry + (dpopt,), metrics

    def _separate_dp_steps(self, pp, popt, ptx, normalizer, batch, dp, keys, split, coef,
                           kl_limit, form):  # fmt: skip
        """``lfd.term=separate``: after PPO's updates, as many D_p-only steps (eq. 5 term) with
        an Adam state and a KL budget of their own (KL on E from the post-PPO policy). A step
        with no selected frame, and runs of another form (a swept ``lfd.term``), change
        nothing (no Adam momentum step without a D_p gradient)."""
        net = self.networks
        mean, log_std = net.dist_params(pp, normalizer, batch.obs)
        logp_ref = net.raw_log_prob(batch.raw_action, mean, log_std)
        on = True if isinstance(form, str) else form == CATEGORICAL["lfd.term"].index("separate")

        def loss(p, dp_mb):
            m, s = net.dist_params(p, normalizer, dp_mb.obs)
            term, _ = self.guidance.term(dp_mb, net.raw_log_prob(dp_mb.raw_action, m, s),
                                         "unclipped", 0.0)  # fmt: skip
            return coef * term

        def step(carry, dp_mb):
            p, o, stopped = carry
            if kl_limit is not None:
                m, s = net.dist_params(p, normalizer, batch.obs)
                kl = losses.approx_kl(net.raw_log_prob(batch.raw_action, m, s) - logp_ref)
                stopped = stopped | (kl > kl_limit)
            g = jax.grad(loss)(p, dp_mb)
            upd, new_o = ptx.update(g, o, p)
            new_p = optax.apply_updates(p, upd)
            keep = stopped | jnp.logical_not(on) | (jnp.sum(dp_mb.mask) == 0)
            new_p, new_o = _keep_where(keep, (p, o), (new_p, new_o))
            return (new_p, new_o, stopped), 1.0 - keep.astype(jnp.float32)

        def one_pass(carry, k):
            return jax.lax.scan(step, carry, split(dp, jax.random.fold_in(k, 1)))

        (pp, popt, _), upd = jax.lax.scan(one_pass, (pp, popt, jnp.array(False)), keys)
        return pp, popt, jnp.sum(upd)

    def _constrain_envs(self, env_state):
        if self.mesh is None:
            return env_state
        spec = NamedSharding(self.mesh, PartitionSpec("data"))
        return jax.tree.map(lambda x: jax.lax.with_sharding_constraint(x, spec), env_state)

    def run_epochs(self, ts: TrainingState, demos, num_epochs: int, pools=None):
        """``num_epochs`` epochs of one run in a lax.scan; metrics stacked [num_epochs].
        ``pools``: the epochs' reset-pool refreshes (``chunk_pools``), [num_epochs] each."""
        return jax.lax.scan(lambda s, p: self.epoch(s, demos, p), ts, pools, length=num_epochs)

    def train(self, key: jax.Array, lfd_ratio: float | jax.Array | None = None, hparams=None):
        """Pure full training of one run: ``jax.jit(jax.vmap(trainer.train))(keys)`` works."""
        ts = self.pretrain(self.init(key, lfd_ratio, hparams), self.demos)
        return self.run_epochs(ts, self.demos, self.config.num_epochs)

    def evaluate_one(self, policy_params, normalizer, key, initial=None):
        return acting.evaluate(
            self.env, self.networks, policy_params, normalizer, key,
            self.config.num_eval_envs, self.env.episode_length, initial,
        )  # fmt: skip

    # ----- batched, jitted entry points (runs axis first) -------------------------------
    def run_keys(self) -> jax.Array:
        """Per-run PRNG keys: run (seed i, grid point j) uses PRNGKey(seed + i)."""
        return jnp.stack(
            [jax.random.PRNGKey(self.config.run_seed(r)) for r in range(self.config.num_runs)]
        )

    def run_ratios(self) -> jax.Array:
        return jnp.asarray(np.tile(np.asarray(self.config.ratios, np.float32), self.config.seeds))

    def run_hparams(self) -> dict[str, jax.Array]:
        """Per-run swept settings other than the ratio: {key: [R]} (categorical: an index)."""
        out = {}
        for key in self.config.per_run_keys:
            if key == "lfd.ratio":
                continue
            vals = [g[key] for g in self.config.grid]
            if key in CATEGORICAL:
                vals = np.asarray([CATEGORICAL[key].index(v) for v in vals], np.int32)
            elif key == "lfd.stop_epoch":
                vals = np.asarray(vals, np.int32)
            else:
                vals = np.asarray(vals, np.float32)
            out[key] = jnp.asarray(np.tile(vals, self.config.seeds))
        return out

    @functools.cached_property
    def resets(self):
        """jit: reset keys [R, M, 2] -> the envs' fresh states [R, M, ...]: the one compiled MJX
        reset that init, eval and the chunks' reset pools share (one program for M = 2 x
        num_envs: init's and eval's first states and pools, two epochs' pools of a chunk),
        instead of MJX forwards inside each of their programs."""
        fn = jax.vmap(self.env.inner_reset)
        return self._stored(*_jit_pair(fn, _cheap_compile()), "reset")

    @functools.cached_property
    def _initial_keys(self):
        return jax.jit(jax.vmap(self.env.initial_keys))

    def initial_states(self, keys: jax.Array):
        """Reset keys [R, N, 2] -> the envs' first states and reset pool [R, 2N, ...]
        (``TrainingEnv.initial_states``), from the shared reset program."""
        return self.resets(self._initial_keys(keys))

    @functools.cached_property
    def _pool_keys(self):
        """jit: the envs' ``reset_rng`` [R, N, 2] -> a chunk's reset-pool refreshes: the epochs'
        next ``reset_rng`` [R, n, N, 2] and their pools' reset keys in pieces of [R, 2N, 2]
        (the reset program's shape; the last piece padded)."""
        n, b = self.config.chunk_epochs, self.config.ppo.num_envs

        def refresh(rng, _):  # as ``TrainingEnv.refresh`` draws them
            nxt, keys = self.env.pool_keys(rng)
            return nxt, (nxt, keys)

        def chain(rng):  # one run's n refreshes
            return jax.lax.scan(refresh, rng, None, length=n)[1]

        def fn(rng):
            rngs, keys = jax.vmap(chain)(rng)
            pieces = -(-n // 2)
            keys = keys.reshape(keys.shape[0], n * b, 2)
            keys = jnp.pad(keys, ((0, 0), (0, 2 * pieces * b - n * b), (0, 0)))
            return rngs, tuple(jnp.split(keys, pieces, axis=1))

        return jax.jit(fn)

    def chunk_pools(self, ts: TrainingState):
        """The reset-pool refreshes of a chunk starting from ``ts`` (batched), from the shared
        reset program: (next ``reset_rng`` [R, n, N, 2], states in pieces [R, 2N, ...])."""
        rngs, keys = self._pool_keys(ts.env_state.info["reset_rng"])
        return rngs, tuple(self.resets(k) for k in keys)

    def _pools_outside(self, ts: TrainingState) -> bool:
        """Whether a chunk takes its reset pools from ``chunk_pools`` (no MJX reset in the chunk
        program, which makes its trace and compile much cheaper): without a mesh, and while a
        chunk's pools take at most ``POOL_BYTES``."""
        pool = ts.env_state.info["reset_pool"]
        size = sum(x.size * x.dtype.itemsize for x in jax.tree.leaves(pool))
        return self.mesh is None and size * self.config.chunk_epochs <= POOL_BYTES

    @functools.cached_property
    def _init_env_keys(self):
        return jax.jit(jax.vmap(self.env_keys))

    @functools.cached_property
    def _eval_keys(self):
        """jit: key -> (the runs' eval keys [R, 2], their episodes' reset keys [R, E, 2])."""

        def fn(key):
            keys = jax.random.split(key, self.config.num_runs)
            episode = functools.partial(acting.episode_keys, num_envs=self.config.num_eval_envs)
            return keys, jax.vmap(episode)(keys)

        return jax.jit(fn)

    @functools.cached_property
    def init_runs(self):
        """(keys [R], ratios [R][, hparams {key: [R]}]) -> batched state, pre-trained when the
        method does (the demos enter as an argument, not a constant): the shared reset
        program (``initial_states``), then the init program (``init_runs.stored``; with a
        mesh, one program that resets too). Runs are initialised with ``lax.map``
        (sequentially): a vmapped orthogonal initialiser batches LAPACK QR, which deadlocks
        jaxlib 0.10's CPU runtime for >= 6 runs on 2 cores."""

        def fn(keys, ratios, hparams, demos, initial):
            state = jax.lax.map(lambda a: self.pretrain(self.init(*a), demos),
                                (keys, ratios, hparams, initial))  # fmt: skip
            return jax.tree.map(strong, state)  # as a restored state is: no weak types

        # BC pre-training runs thousands of SGD steps: compiled normally
        cheap = None if self.guidance.pretrains() else _cheap_compile()
        jitted = self._stored(*_jit_pair(fn, cheap, out_shardings=self._state_shardings(fn)),
                              "init")  # fmt: skip

        def init_runs(keys, ratios, hparams=None):
            hparams = self.run_hparams() if hparams is None else hparams
            initial = None if self.mesh is not None else self.initial_states(
                self._init_env_keys(keys))  # fmt: skip
            return jitted(keys, ratios, hparams, self.demos, initial)

        init_runs.stored = jitted
        return init_runs

    def abstract_state(self):
        """The batched state's shapes and dtypes (``jax.eval_shape`` of ``init_runs``): read from
        the stored reset and init programs when there are (no tracing), else traced."""
        keys, ratios = self.run_keys(), self.run_ratios()
        if self.mesh is None:
            env_keys = jax.eval_shape(self._init_env_keys, keys)  # nothing compiled here
            initial = self.resets.out_shapes(jax.eval_shape(self._initial_keys, env_keys))
            if initial is not None:
                out = self.init_runs.stored.out_shapes(keys, ratios, self.run_hparams(),
                                                       self.demos, initial)  # fmt: skip
                if out is not None:
                    return out
        return jax.eval_shape(self.init_runs, keys, ratios)

    def train_runs(self):
        """Trains every run (seeds x ratios) to the end in one program: (state, metrics [R, E])."""
        state = self.init_runs(self.run_keys(), self.run_ratios())
        n = self.config.num_epochs
        fn = jax.jit(jax.vmap(lambda ts, d: self.run_epochs(ts, d, n), in_axes=(0, None)))
        return fn(state, self.demos)

    @functools.cached_property
    def chunk(self):
        """(batched state, demos) -> (state, metrics [R, chunk]): jit(vmap(scan(epoch))), its
        reset pools from the shared reset program (``chunk_pools``) when ``_pools_outside``,
        else refreshed inside. ``chunk.lower(state, demos)`` lowers the program it calls;
        ``chunk.args(state, demos)`` gives (that program, its arguments)."""
        n = self.config.chunk_epochs

        def fn(ts, d):
            return self.run_epochs(ts, d, n)

        def fn_pools(ts, d, rngs, pieces):  # one run: pieces [2N, ...] -> pools [n, N, ...]
            b = self.config.ppo.num_envs
            states = jax.tree.map(
                lambda *x: jnp.concatenate(x)[: n * b].reshape((n, b) + x[0].shape[1:]), *pieces
            )
            return self.run_epochs(ts, d, n, (rngs, states))

        kw = dict(donate_argnums=0)
        if self.mesh is None:
            outside = self._with_env_options(jax.vmap(fn_pools, in_axes=(0, None, 0, 0)),
                                             "chunk-pools", **kw)  # fmt: skip
        else:
            shard = self.state_shardings(self.abstract_state())
            rep = NamedSharding(self.mesh, PartitionSpec())
            kw.update(in_shardings=(shard, rep), out_shardings=(shard, rep))
            outside = None
        inside = self._with_env_options(jax.vmap(fn, in_axes=(0, None)), "chunk", **kw)

        def args(ts, demos):
            if self._pools_outside(ts):  # False with a mesh (no outside program)
                return outside, (ts, demos, *self.chunk_pools(ts))
            return inside, (ts, demos)

        def chunk(ts, demos):
            program, a = args(ts, demos)
            return program(*a)

        def lower(ts, demos):
            program, a = args(ts, demos)
            return program.lower(*a)

        chunk.lower, chunk.args = lower, args
        chunk._cache_size = lambda: sum(p._cache_size() for p in (inside, outside) if p)
        return chunk

    @functools.cached_property
    def evaluate(self):
        """(batched state, key) -> metrics [R]: the shared reset program, then the eval program
        (``evaluate.stored``: jit(vmap(eval)); with a mesh, one program that resets too)."""

        def fn(ts, keys, initial):
            return jax.vmap(self.evaluate_one)(ts.policy_params, ts.normalizer, keys, initial)

        jitted = self._with_env_options(fn, "evaluate", eval_envs=True)

        def args(ts, key):
            keys, episode_keys = self._eval_keys(key)
            initial = None if self.mesh is not None else self.initial_states(episode_keys)
            return ts, keys, initial

        def evaluate(ts, key):
            return jitted(*args(ts, key))

        evaluate.stored = jitted
        evaluate.lower = lambda ts, key: jitted.lower(*args(ts, key))
        return evaluate

    def _with_env_options(self, fn, name: str, eval_envs=False, **jit_kw) -> executables.Stored:
        """``_stored(jit(fn))`` compiled with the env's ``compiler_options`` (nested calls go to
        a plain jit: compile options are top-level only)."""
        jitted, nested = _jit_pair(fn, compiler_options(self.env), **jit_kw)
        return self._stored(jitted, nested, name, eval_envs=eval_envs)

    def _stored(self, jitted, nested, name: str, eval_envs=False) -> executables.Stored:
        """``jitted`` with its executables kept on disk (``executables``), keyed by the config
        (less what its program does not read: total_steps, and num_eval_envs outside eval) and
        the env's wrapper classes."""
        cfg = dataclasses.replace(self.config, total_steps=0)
        if not eval_envs:
            cfg = dataclasses.replace(cfg, num_eval_envs=0)
        env, kinds = self.env, []
        while env is not None and len(kinds) < 16:
            kinds.append(f"{type(env).__module__}.{type(env).__qualname__}")
            env = getattr(env, "env", None)
        return executables.Stored(jitted, name, repr((cfg, kinds)), nested)

    def _state_shardings(self, fn):
        if self.mesh is None:
            return None
        abstract = jax.eval_shape(fn, self.run_keys(), self.run_ratios(), self.run_hparams(),
                                  self.demos, None)  # fmt: skip
        return self.state_shardings(abstract)

    def state_shardings(self, abstract_state: TrainingState):
        """Env-state leaves [R, B, ...] sharded on B over the mesh; everything else replicated."""
        rep = NamedSharding(self.mesh, PartitionSpec())
        env = NamedSharding(self.mesh, PartitionSpec(None, "data"))
        shard = jax.tree.map(lambda _: rep, abstract_state)
        return shard.replace(env_state=jax.tree.map(lambda _: env, abstract_state.env_state))


def make_env(config: TrainConfig):
    """The batched training env for ``config`` (time limit, truncation, auto-reset)."""
    env = envs_registry.make(config.env, **dict(config.env_overrides))
    length = config.episode_length or env.episode_length
    return envs_registry.TrainingEnv(env, length, obs_limit=config.diverged_obs_limit)


def make_train(config: TrainConfig, demos: DemoFrames | None = None, env=None) -> Trainer:
    """Validates ``config`` and builds the ``Trainer``; nothing is compiled here.

    Args:
      config: the run's frozen config.
      demos: demonstration frames (required when any run's LfD ratio is > 0).
      env: optional pre-built batched env (defaults to ``make_env(config)``).
    """
    config.validate()
    guidance.validate(config)
    env = env or make_env(config)
    networks = make_networks(env.observation_size, env.action_size, config.ppo)
    max_ratio = max(config.ratios)
    if max_ratio > 0:
        if demos is None:
            raise ValueError("lfd.ratio > 0 needs demonstrations (pass demos=...)")
        check_demos(demos, env)
    else:
        demos = None
    capacity = max_demo_frames(max_ratio, config.ppo.batch_size, config.ppo.num_minibatches)
    mesh = None
    if config.num_devices > 1:
        devices = jax.devices()
        if len(devices) < config.num_devices:
            raise ValueError(
                f"num_devices = {config.num_devices} but only {len(devices)} device(s) are visible"
            )
        mesh = Mesh(np.asarray(devices[: config.num_devices]), ("data",))
    method = guidance.make(config.lfd, networks, capacity)
    return Trainer(config, env, networks, demos, capacity, mesh, method)


def check_demos(demos: DemoFrames, env) -> None:
    """Demo sizes must match the env's observation and action sizes."""
    if demos.obs.shape[-1] != env.observation_size or demos.action.shape[-1] != env.action_size:
        raise ValueError(
            f"demonstrations have obs/action sizes {demos.obs.shape[-1]}/{demos.action.shape[-1]} "
            f"but the env has {env.observation_size}/{env.action_size}"
        )
    if demos.obs.shape[0] < 1:
        raise ValueError("demonstration set is empty")
