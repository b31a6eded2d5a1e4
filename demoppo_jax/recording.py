"""Recording expert demonstrations by rolling a policy out in a registered env.

``record_episodes`` runs ``num_episodes`` complete episodes in parallel (``jax.vmap`` over
envs, ``jax.lax.scan`` over time, one ``jax.jit``-compiled rollout per group of envs) and
returns flat numpy frame arrays whose keys match ``demos.from_arrays``::

    rec = record_episodes(env, policy_fn, num_episodes=64, key=jax.random.key(0))
    ds = demos.from_arrays(**rec, env="ant", expert={"algo": "sac", "train_steps": 10**6},
                           seed=0)
    demos.save(ds, demos.default_path("ant"))
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from demoppo_jax.envs.wrappers import env_jit, strong, where_batch

__all__ = ["record_episodes"]

PolicyFn = Callable[[jax.Array, jax.Array], jax.Array]


def _make_rollout(env: Any, policy_fn: PolicyFn, episode_length: int, action_size: int):
    """Returns jit(rollout(reset_keys [B], policy_key) -> per-step arrays [T, B, ...])."""

    def rollout(reset_keys: jax.Array, policy_key: jax.Array) -> dict[str, jax.Array]:
        state = jax.tree.map(strong, jax.vmap(env.reset)(reset_keys))
        b = reset_keys.shape[0]

        def step(carry, t):
            state, ended, key = carry
            key, k_act = jax.random.split(key)
            action = jnp.asarray(policy_fn(state.obs, k_act), jnp.float32)
            action = jnp.clip(action.reshape(b, action_size), -1.0, 1.0)
            nstate = jax.tree.map(strong, jax.vmap(env.step)(state, action))
            nstate = jax.tree.map(
                lambda new, old: new.astype(old.dtype) if hasattr(old, "dtype") else new,
                nstate,
                state,
            )
            terminated = nstate.done > 0
            valid = ~ended
            truncated = (t == episode_length - 1) & ~terminated
            frame = {
                "obs": state.obs.astype(jnp.float32),
                "next_obs": nstate.obs.astype(jnp.float32),
                "action": action,
                "reward": nstate.reward.astype(jnp.float32),
                "terminated": terminated & valid,
                "truncated": truncated & valid,
                "valid": valid,
            }
            ended = ended | terminated
            # Finished envs keep their last state (their further frames are masked out anyway).
            state = jax.tree.map(lambda o, n: where_batch(ended, o, n), state, nstate)
            return (state, ended, key), frame

        carry = (state, jnp.zeros((b,), bool), policy_key)
        _, frames = jax.lax.scan(step, carry, jnp.arange(episode_length))
        return frames

    return env_jit(env, rollout)


def record_episodes(
    env: Any,
    policy_fn: PolicyFn,
    *,
    num_episodes: int,
    key: jax.Array,
    episode_length: int | None = None,
    max_parallel: int | None = None,
    progress: bool = False,
) -> dict[str, np.ndarray]:
    """Rolls out ``num_episodes`` full episodes of ``env`` under ``policy_fn``.

    Args:
      env: a ``brax.envs.base.Env`` (e.g. ``envs.make(name)``): unbatched ``reset(rng)`` /
        ``step(state, action)``, ``state.done`` = termination only.
      policy_fn: ``policy_fn(obs [B, obs_size], key) -> action [B, action_size]``, traceable by
        JAX. Actions are clipped to ``[-1, 1]`` before stepping; the clipped action is recorded.
      num_episodes: number of episodes to record (>= 1).
      key: PRNG key; one reset key per episode and one policy key stream per group come from it.
        Results are deterministic for a given ``key`` and ``max_parallel``.
      episode_length: time limit; defaults to ``env.episode_length`` (set by ``envs.make``).
      max_parallel: run at most this many envs at once (groups are padded to this size so the
        rollout compiles once); default: all ``num_episodes`` at once.
      progress: show a tqdm progress bar over groups.

    Returns:
      dict of numpy arrays whose keys match ``demos.from_arrays``: ``obs``, ``next_obs``
      ``[N, obs_size]``, ``action`` ``[N, action_size]``, ``reward``, ``terminated``,
      ``truncated``, ``episode_id`` ``[N]`` and ``episode_returns`` ``[num_episodes]``
      (float64 sums of each episode's rewards). Frame order is episode by episode, in time
      order. An episode ends at its first termination (later steps are dropped) or after
      ``episode_length`` steps (last frame ``truncated``), so ``N <= num_episodes *
      episode_length``.
    """
    num_episodes = int(num_episodes)
    if num_episodes < 1:
        raise ValueError(f"num_episodes must be >= 1, got {num_episodes}")
    if episode_length is None:
        episode_length = getattr(env, "episode_length", None)
        if episode_length is None:
            raise ValueError(
                "episode_length not given and env has no 'episode_length' attribute "
                "(build the env with envs.make(name) or pass episode_length=)"
            )
    episode_length = int(episode_length)
    if episode_length < 1:
        raise ValueError(f"episode_length must be >= 1, got {episode_length}")
    group = num_episodes if max_parallel is None else min(int(max_parallel), num_episodes)
    if group < 1:
        raise ValueError(f"max_parallel must be >= 1, got {max_parallel}")
    action_size = int(env.action_size)
    num_groups = -(-num_episodes // group)

    key_reset, key_policy = jax.random.split(key)
    reset_keys = jax.random.split(key_reset, num_groups * group)
    policy_keys = jax.random.split(key_policy, num_groups)
    rollout = _make_rollout(env, policy_fn, episode_length, action_size)

    groups = range(num_groups)
    if progress:
        from tqdm.auto import tqdm

        groups = tqdm(groups, desc="recording", unit="group")

    chunks: dict[str, list[np.ndarray]] = {
        k: []
        for k in ("obs", "next_obs", "action", "reward", "terminated", "truncated", "episode_id")
    }
    returns: list[np.ndarray] = []
    for g in groups:
        frames = rollout(reset_keys[g * group : (g + 1) * group], policy_keys[g])
        # [T, B, ...] -> [B, T, ...]; drop padding envs of the last group.
        n_real = min(group, num_episodes - g * group)
        frames = {k: np.swapaxes(np.asarray(v), 0, 1)[:n_real] for k, v in frames.items()}
        valid = frames.pop("valid")
        ids = np.broadcast_to((g * group + np.arange(n_real, dtype=np.int32))[:, None], valid.shape)
        for k, v in frames.items():
            chunks[k].append(v[valid])
        chunks["episode_id"].append(ids[valid])
        returns.append(np.where(valid, frames["reward"].astype(np.float64), 0.0).sum(axis=1))

    out = {k: np.concatenate(v, axis=0) for k, v in chunks.items()}
    out["episode_id"] = out["episode_id"].astype(np.int32)
    out["episode_returns"] = np.concatenate(returns)
    return out
