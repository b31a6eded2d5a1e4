"""Acting: the rollout scan over a batch of envs and deterministic evaluation."""

from __future__ import annotations

import jax
import jax.numpy as jnp
from brax.envs.base import State
from flax import struct


@struct.dataclass
class Transition:
    """One step of a batch of envs; every field has leading dims [T, B] after ``unroll``."""

    obs: jax.Array  # s_t
    action: jax.Array  # env action in [-1, 1]
    raw_action: jax.Array  # pre-transform sample
    reward: jax.Array  # r_t (unscaled)
    next_obs: jax.Array  # s_{t+1} before any auto-reset
    termination: jax.Array  # 1 if s_{t+1} is terminal
    done: jax.Array  # 1 if the episode ended at this step (terminated or truncated)
    episode_return: jax.Array  # finished episode's return where done
    episode_length: jax.Array  # finished episode's length where done
    diverged: jax.Array  # 1 if the simulation diverged at this step (ended as a termination)
    metrics: dict  # the env's own per-step ``state.metrics`` (task terms, distances, contacts)


def unroll(env, networks, policy_params, normalizer, env_state: State, key, length: int,
           pool=None):  # fmt: skip
    """Collects ``length`` steps from the batched ``env`` (an ``envs.TrainingEnv``), after a
    reset-pool refresh (``pool``: its states, computed elsewhere; ``TrainingEnv.refresh``)."""

    def step(state: State, k):
        with jax.named_scope("policy"):
            action, raw, _ = networks.sample(policy_params, normalizer, state.obs, k)
        with jax.named_scope("env_step"):
            nstate, diverged = env.step_diverged(state, action)
        trunc = nstate.info["truncation"]
        tr = Transition(
            obs=state.obs,
            action=action,
            raw_action=raw,
            reward=nstate.reward,
            next_obs=nstate.info["final_obs"],
            termination=nstate.done * (1.0 - trunc),
            done=nstate.done,
            episode_return=nstate.info["episode_return"],
            episode_length=nstate.info["episode_length"],
            diverged=diverged,
            metrics=dict(nstate.metrics),
        )
        return nstate, tr

    with jax.named_scope("reset_pool"):
        env_state = env.refresh(env_state, pool)  # fresh initial states for envs that end
    return jax.lax.scan(step, env_state, jax.random.split(key, length))


def episode_keys(key: jax.Array, num_envs: int) -> jax.Array:
    """The reset keys [num_envs, 2] of ``evaluate``'s episodes."""
    return jax.random.split(key, num_envs)


def evaluate(env, networks, policy_params, normalizer, key, num_envs: int, episode_length: int,
             initial=None):  # fmt: skip
    """Mean/std return of ``num_envs`` deterministic-policy episodes (no auto-reset used).

    ``env`` is a batched ``envs.TrainingEnv``; steps after an episode's first end are masked.
    ``initial``: ``env.initial_states`` of the episodes' reset keys, computed elsewhere.
    """
    state = env.reset(episode_keys(key, num_envs), initial)

    def step(carry, _):
        state, ret, length, alive = carry
        action = networks.deterministic(policy_params, normalizer, state.obs)
        nstate = env.step(state, action)
        ret = ret + alive * nstate.reward
        length = length + alive
        alive = alive * (1.0 - nstate.done)
        return (nstate, ret, length, alive), None

    z = jnp.zeros((num_envs,))
    (_, ret, length, _), _ = jax.lax.scan(
        step, (state, z, z, jnp.ones((num_envs,))), None, length=episode_length
    )
    return {
        "eval/episode_reward": jnp.mean(ret),
        "eval/episode_reward_std": jnp.std(ret),
        "eval/episode_length": jnp.mean(length),
    }
