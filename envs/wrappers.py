"""Time limit, truncation and auto-reset, applied once to a batch of envs.

``TrainingEnv`` wraps a registered single env into a batched env (leading axis = env index):

* ``done`` = termination OR truncation; ``info['truncation']`` marks time-limit ends, so the
  learner bootstraps the value there (a time limit is not a terminal state);
* ``info['final_obs']`` is the observation reached by the step *before* any reset, so the
  value of the true next state can be bootstrapped at truncation;
* done envs restart from a **fresh random initial state** taken from a per-env *reset pool*
  (unlike Brax's wrapper, which replays one cached first state forever). ``refresh`` draws a
  new pool with new keys once per epoch, so a step never pays for a reset (a ``lax.cond``
  would not help: under ``vmap`` over seeds it becomes a select that computes the reset every
  step); the trainer's chunks take the pools from its shared reset program instead
  (``pool_keys`` gives their keys). An env that ends twice within one epoch restarts from the
  same pooled state both times;
* ``info['episode_return'] / info['episode_length']`` hold the running return/length; on a
  done step they hold the finished episode's totals (zeroed on the next step);
* a step whose observation or reward is non-finite or whose observation exceeds ``obs_limit``
  in magnitude (``None``: no check; a diverged simulation, e.g. an arm pinned between a mocap
  obstacle and the floor) *terminates* the episode with reward 0 and a zeroed final
  observation (flagged by ``step_diverged``); the env restarts from its pooled state, so one
  bad env among thousands cannot poison the normaliser or the loss.
"""

from __future__ import annotations

import functools
import os
import re

import jax
import jax.numpy as jnp
from brax.envs.base import Env, State


def traced_observation_size(reset) -> int:
    """The observation size from an abstract trace of an env's ``reset`` (under a second; a
    jitted reset keeps that trace for the programs that call it), not Brax's
    ``observation_size``, which runs an un-jitted reset (~30 s for MJX hopper on CPU)."""
    return int(jax.eval_shape(reset, jax.random.PRNGKey(0)).obs.shape[-1])


def strong(x):
    """``x`` without a weak type (other leaves as they are), so that states before and after a
    step (a scan carry, a reset and a step state) have identical avals: one compile."""
    return jnp.asarray(x, dtype=jnp.result_type(x)) if isinstance(x, jax.Array) else x


# XLA CPU options for a top-level program that steps at most CPU_STEP_OPTIONS_MAX_ENVS envs side
# by side (one paper-preset run: the CLI's default job): without the fusion emitters, at backend
# optimisation level 1, hopper's, swimmer's and ant's chunks compile in half of XLA's default
# time or less and run no slower; from 8 envs on (2 runs) XLA's defaults run 6-12 % faster
# (bench/cpu_options.py). Other bits than XLA's defaults. XLA_FLAGS wins over both.
CPU_STEP_OPTIONS = {"xla_cpu_use_fusion_emitters": False, "xla_backend_optimization_level": 1}
CPU_STEP_OPTIONS_MAX_ENVS = 4
# an env's CPU_COMPILER_OPTIONS where level 1 runs its epoch slower (JAKA, InMoov): no fusion
# emitters at any width, XLA's own optimisation level
CPU_NO_FUSION_XLA_LEVEL = {
    "xla_cpu_use_fusion_emitters": False,
    "xla_backend_optimization_level": None,
}


def _named_in_xla_flags(key: str) -> bool:
    return re.search(rf"--{re.escape(key)}(=|\s|$)", os.environ.get("XLA_FLAGS", "")) is not None


def compiler_options(env, num_envs: int | None = None) -> dict | None:
    """XLA compile options for a top-level program that steps ``num_envs`` copies of ``env``
    side by side on a CPU backend: ``CPU_STEP_OPTIONS`` where ``num_envs`` is at most
    ``CPU_STEP_OPTIONS_MAX_ENVS`` (None: not known, not used), less those ``XLA_FLAGS`` names,
    updated by the ``CPU_COMPILER_OPTIONS`` of its class (or of an env it wraps; a None value
    drops that option), less those this XLA does not have (``known_options``); None on other
    backends or when nothing is left (XLA's defaults)."""
    if jax.default_backend() != "cpu":
        return None
    narrow = num_envs is not None and num_envs <= CPU_STEP_OPTIONS_MAX_ENVS
    options = {k: v for k, v in CPU_STEP_OPTIONS.items() if narrow and not _named_in_xla_flags(k)}
    while env is not None:
        own = getattr(type(env), "CPU_COMPILER_OPTIONS", None)
        if own is not None:
            options.update(own)
            break
        env = getattr(env, "env", None)
    return known_options({k: v for k, v in options.items() if v is not None}) or None


def env_jit(env, fun=None, num_envs: int | None = None, **jit_kw):
    """``jax.jit`` with ``compiler_options(env, num_envs)``, for a top-level program that steps
    ``env``; ``@env_jit(env)`` as a decorator."""
    options = compiler_options(env, num_envs)
    jit = functools.partial(jax.jit, compiler_options=options, **jit_kw)
    return jit if fun is None else jit(fun)


def known_options(options: dict) -> dict:
    """``options`` less the ones the default backend's XLA does not have, which it would refuse
    ("No such compile option": jaxlib 0.11's CPU has no ``xla_cpu_use_fusion_emitters``). An
    option it has keeps its value, even one it refuses, so the program's compile names it."""
    return {k: v for k, v in options.items() if _has_option(jax.default_backend(), k, v)}


@functools.cache
def _has_option(backend: str, key: str, value) -> bool:
    del backend  # part of the cache key only
    try:  # a scalar program: ~0.1 s, once per option and process
        jax.jit(lambda x: x + 1).lower(0.0).compile(compiler_options={key: value})
    except jax.errors.JaxRuntimeError as e:
        return "No such compile option" not in str(e)
    return True


def where_batch(mask: jax.Array, x: jax.Array, y: jax.Array) -> jax.Array:
    """``x`` where ``mask`` else ``y``, row by row: ``mask`` [B] (or [B, ...]) is broadcast over
    the trailing axes of ``x`` [B, ...]."""
    return jnp.where(mask.reshape(mask.shape + (1,) * (x.ndim - mask.ndim)), x, y)


def _reset_keys(keys: jax.Array) -> tuple[jax.Array, jax.Array, jax.Array]:
    """``reset``'s keys [B, 2] -> the [B, 2] keys of (the reset pool's refreshes, the first
    states, the first pool)."""
    k = jax.vmap(lambda k: jax.random.split(k, 3))(keys)
    return k[:, 0], k[:, 1], k[:, 2]


class TrainingEnv:
    """Batched env with episode limit, truncation and fresh-state auto-reset."""

    def __init__(self, env: Env, episode_length: int, obs_limit: float | None = 1e6):
        self.env = env
        self.episode_length = int(episode_length)
        # |obs| above it counts as a diverged simulation; None: no check (diverged always 0)
        self.obs_limit = None if obs_limit is None else float(obs_limit)
        # one trace of the single env's reset and step per process, whichever program uses them
        # (the observation size's trace too: a cached trace of the same jitted reset)
        self._reset1, self._step1 = jax.jit(env.reset), jax.jit(env.step)
        self.observation_size = traced_observation_size(self._reset1)
        self.action_size = env.action_size

    @property
    def unwrapped(self) -> Env:
        return self.env

    def inner_reset(self, keys: jax.Array) -> State:
        """keys: [B, 2] -> the wrapped env's fresh states (no wrapper fields)."""
        return jax.tree.map(strong, jax.vmap(self._reset1)(keys))

    @staticmethod
    def _as_pool(rs: State) -> dict:
        return {"pipeline_state": rs.pipeline_state, "obs": rs.obs, "info": rs.info}

    @staticmethod
    def pool_keys(rng: jax.Array) -> tuple[jax.Array, jax.Array]:
        """A refresh's keys: the envs' ``reset_rng`` [B, 2] -> (their next ``reset_rng``, the
        new pool's reset keys), each [B, 2]."""
        keys = jax.vmap(jax.random.split)(rng)
        return keys[:, 0], keys[:, 1]

    def refresh(self, state: State, pool: tuple[jax.Array, State] | None = None) -> State:
        """Draws a new reset pool (one fresh initial state per env) with new keys. ``pool``:
        (next ``reset_rng``, ``inner_reset`` of the new keys) from ``pool_keys``, when the
        caller computed the resets in another program (the trainer's shared reset program)."""
        if pool is None:
            rng, keys = self.pool_keys(state.info["reset_rng"])
            pool = (rng, self.inner_reset(keys))
        info = dict(state.info, reset_rng=pool[0], reset_pool=self._as_pool(pool[1]))
        return state.replace(info=info)

    @staticmethod
    def initial_keys(keys: jax.Array) -> jax.Array:
        """``reset``'s keys [B, 2] -> the [2B, 2] reset keys of its first states and first pool."""
        _, k_first, k_pool = _reset_keys(keys)
        return jnp.concatenate([k_first, k_pool])

    def initial_states(self, keys: jax.Array) -> State:
        """keys: [B, 2] -> the fresh states [2B] (first states, then the reset pool) that
        ``reset(keys)`` starts from: one batched ``inner_reset`` (one MJX forward in the
        program, not two)."""
        return self.inner_reset(self.initial_keys(keys))

    def reset(self, keys: jax.Array, initial: State | None = None) -> State:
        """keys: [B, 2] -> batched State. ``initial``: ``initial_states(keys)``, when the caller
        computed it in another program (the trainer's shared reset program)."""
        both = self.initial_states(keys) if initial is None else initial
        rng = _reset_keys(keys)[0]
        b = keys.shape[0]
        state, pool = jax.tree.map(lambda x: x[:b], both), jax.tree.map(lambda x: x[b:], both)
        zeros = jnp.zeros((b,), jnp.float32)
        info = dict(state.info)
        info.update(
            reset_rng=rng,
            reset_pool=self._as_pool(pool),
            steps=jnp.zeros((b,), jnp.int32),
            truncation=zeros,
            final_obs=state.obs,
            episode_return=zeros,
            episode_length=zeros,
        )
        return state.replace(done=zeros, reward=zeros, info=info)

    def step(self, state: State, action: jax.Array) -> State:
        """state: batched State, action: [B, A] in [-1, 1]."""
        return self.step_diverged(state, action)[0]

    def step_diverged(self, state: State, action: jax.Array) -> tuple[State, jax.Array]:
        """``step``, plus the [B] flags of the envs whose simulation diverged at this step (not
        kept in the state, whose structure stays that of older checkpoints)."""
        own = ("reset_rng", "reset_pool", "steps", "truncation", "final_obs", "episode_return",
               "episode_length")  # fmt: skip
        prev_done = state.done
        inner_info = {k: v for k, v in state.info.items() if k not in own}
        with jax.named_scope("physics"):
            nstate = jax.vmap(self._step1)(state.replace(info=inner_info), action)
        nstate = jax.tree.map(strong, nstate)
        steps = state.info["steps"] + 1
        if self.obs_limit is None:
            diverged = jnp.zeros_like(steps, jnp.float32)
        else:
            obs_ok = jnp.all(jnp.abs(nstate.obs) <= self.obs_limit, axis=-1)  # False for NaN
            diverged = 1.0 - (obs_ok & jnp.isfinite(nstate.reward)).astype(jnp.float32)
        terminated = jnp.maximum(nstate.done.astype(jnp.float32), diverged)
        truncation = jnp.where(steps >= self.episode_length, 1.0 - terminated, 0.0)
        done = jnp.maximum(terminated, truncation)
        reward = jnp.where(diverged > 0, 0.0, nstate.reward.astype(jnp.float32))
        ep_return = state.info["episode_return"] * (1.0 - prev_done) + reward
        ep_length = state.info["episode_length"] * (1.0 - prev_done) + 1.0

        pool = state.info["reset_pool"]
        sel = lambda x, y: where_batch(done > 0, x, y)  # noqa: E731
        final_obs = where_batch(diverged > 0, jnp.zeros_like(nstate.obs), nstate.obs)
        nstate = nstate.replace(
            pipeline_state=jax.tree.map(sel, pool["pipeline_state"], nstate.pipeline_state),
            obs=sel(pool["obs"], nstate.obs),
            info=jax.tree.map(sel, pool["info"], nstate.info),
        )
        info = dict(nstate.info)
        info.update(
            reset_rng=state.info["reset_rng"],
            reset_pool=pool,
            steps=jnp.where(done > 0, 0, steps),
            truncation=truncation,
            final_obs=final_obs,
            episode_return=ep_return,
            episode_length=ep_length,
        )
        return nstate.replace(done=done, reward=reward, info=info), diverged
