"""Tiny pure-JAX probe environments with known answers (rejax-style) for algorithm tests.

* ``probe_value``: constant observation, reward +1, terminates after one step: V(s) = 1 exactly.
* ``probe_reach``: observation is a random target t in [-0.8, 0.8]^d; reward 1 - |a - t|^2 / d;
  an episode lasts ``episode_length`` steps with a new target each step. The optimal policy is
  a = t, so PPO must drive the mean return towards ``episode_length``.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from brax.envs.base import Env, State

from demoppo_jax.envs.registry import register


class ProbeValue(Env):
    def __init__(self, obs_size: int = 2):
        self._obs_size = obs_size

    def reset(self, rng: jax.Array) -> State:
        obs = jnp.ones((self._obs_size,), jnp.float32)
        return State(None, obs, jnp.zeros(()), jnp.zeros(()), {"reward_one": jnp.zeros(())}, {})

    def step(self, state: State, action: jax.Array) -> State:
        one = jnp.ones(())
        return state.replace(reward=one, done=one, metrics={**state.metrics, "reward_one": one})

    @property
    def observation_size(self) -> int:
        return self._obs_size

    @property
    def action_size(self) -> int:
        return 1

    @property
    def backend(self) -> str:
        return "jax"


class ProbeReach(Env):
    def __init__(self, action_size: int = 2):
        self._action_size = action_size

    def _target(self, rng: jax.Array) -> jax.Array:
        return jax.random.uniform(rng, (self._action_size,), minval=-0.8, maxval=0.8)

    def reset(self, rng: jax.Array) -> State:
        rng, key = jax.random.split(rng)
        zero = jnp.zeros(())
        return State(None, self._target(key), zero, zero, {"reward_reach": zero}, {"rng": rng})

    def step(self, state: State, action: jax.Array) -> State:
        rng, key = jax.random.split(state.info["rng"])
        err = jnp.sum((jnp.clip(action, -1, 1) - state.obs) ** 2) / self._action_size
        reward = 1.0 - err
        return state.replace(
            obs=self._target(key),
            reward=reward,
            done=jnp.zeros(()),
            metrics={**state.metrics, "reward_reach": reward},
            info={**state.info, "rng": rng},
        )

    @property
    def observation_size(self) -> int:
        return self._action_size

    @property
    def action_size(self) -> int:
        return self._action_size

    @property
    def backend(self) -> str:
        return "jax"


register(
    "probe_value",
    lambda obs_size: ProbeValue(obs_size),
    lambda: {"episode_length": 10, "obs_size": 2},  # obs_size: observation width
    description="one-step +1 reward probe (V = 1)",
)
register(
    "probe_reach",
    lambda action_size: ProbeReach(action_size),
    lambda: {"episode_length": 8, "action_size": 2},  # action_size: target/action width
    description="match-the-target probe (optimal a = obs)",
)
