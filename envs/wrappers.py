"""Time limit, truncation and auto-reset, applied once to a batch of envs.

``TrainingEnv`` wraps a registered single env into a batched env (leading axis = env index):

* ``done`` = termination OR truncation; ``info['truncation']`` marks time-limit ends, so the
  learner bootstraps the value there (a time limit is not a terminal state);
* ``info['final_obs']`` is the observation reached by the step *before* any reset, so the
  value of the true next state can be bootstrapped at truncation;
* done envs restart from a **fresh random initial state** (a new reset key each time, unlike
  Brax's wrapper that replays one cached first state); the reset is computed under
  ``lax.cond(any(done))`` so steps without an episode end pay nothing for it;
* ``info['episode_return'] / info['episode_length']`` hold the running return/length; on a
  done step they hold the finished episode's totals (zeroed on the next step).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from brax.envs.base import Env, State


def _strong(x):
    """Strips weak types so reset and step states have identical avals (one compile)."""
    return jnp.asarray(x, dtype=jnp.result_type(x)) if isinstance(x, jax.Array) else x


def _where_batch(done: jax.Array, x: jax.Array, y: jax.Array) -> jax.Array:
    return jnp.where(done.reshape(done.shape + (1,) * (x.ndim - done.ndim)), x, y)


class TrainingEnv:
    """Batched env with episode limit, truncation and fresh-state auto-reset."""

    def __init__(self, env: Env, episode_length: int):
        self.env = env
        self.episode_length = int(episode_length)
        # eval_shape: Brax's observation_size runs an un-jitted reset (~20 s for MJX on CPU).
        obs = jax.eval_shape(env.reset, jax.random.PRNGKey(0)).obs
        self.observation_size = int(obs.shape[-1])
        self.action_size = env.action_size

    @property
    def unwrapped(self) -> Env:
        return self.env

    def _inner_reset(self, keys: jax.Array) -> State:
        return jax.tree.map(_strong, jax.vmap(self.env.reset)(keys))

    def reset(self, keys: jax.Array) -> State:
        """keys: [B, 2] -> batched State."""
        keys, reset_keys = jnp.split(jax.vmap(jax.random.split)(keys), 2, axis=1)
        state = self._inner_reset(reset_keys[:, 0])
        b = keys.shape[0]
        zeros = jnp.zeros((b,), jnp.float32)
        info = dict(state.info)
        info.update(
            reset_rng=keys[:, 0],
            steps=jnp.zeros((b,), jnp.int32),
            truncation=zeros,
            final_obs=state.obs,
            episode_return=zeros,
            episode_length=zeros,
        )
        return state.replace(done=zeros, reward=zeros, info=info)

    def step(self, state: State, action: jax.Array) -> State:
        """state: batched State, action: [B, A] in [-1, 1]."""
        own = ("reset_rng", "steps", "truncation", "final_obs", "episode_return", "episode_length")
        prev_done = state.done
        inner_info = {k: v for k, v in state.info.items() if k not in own}
        nstate = jax.vmap(self.env.step)(state.replace(info=inner_info), action)
        nstate = jax.tree.map(_strong, nstate)
        steps = state.info["steps"] + 1
        terminated = nstate.done.astype(jnp.float32)
        truncation = jnp.where(steps >= self.episode_length, 1.0 - terminated, 0.0)
        done = jnp.maximum(terminated, truncation)
        reward = nstate.reward.astype(jnp.float32)
        ep_return = state.info["episode_return"] * (1.0 - prev_done) + reward
        ep_length = state.info["episode_length"] * (1.0 - prev_done) + 1.0

        keys = jax.vmap(jax.random.split)(state.info["reset_rng"])
        rng, reset_keys = keys[:, 0], keys[:, 1]

        def do_reset(ns: State) -> State:
            rs = self._inner_reset(reset_keys)
            sel = lambda x, y: _where_batch(done > 0, x, y)  # noqa: E731
            return ns.replace(
                pipeline_state=jax.tree.map(sel, rs.pipeline_state, ns.pipeline_state),
                obs=jax.tree.map(sel, rs.obs, ns.obs),
                info=jax.tree.map(sel, rs.info, ns.info),
            )

        final_obs = nstate.obs
        nstate = jax.lax.cond(jnp.any(done > 0), do_reset, lambda ns: ns, nstate)
        info = dict(nstate.info)
        info.update(
            reset_rng=rng,
            steps=jnp.where(done > 0, 0, steps),
            truncation=truncation,
            final_obs=final_obs,
            episode_return=ep_return,
            episode_length=ep_length,
        )
        return nstate.replace(done=done, reward=reward, info=info)
