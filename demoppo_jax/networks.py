"""Actor-critic networks: MLPs in flax, a Gaussian policy with state-independent log-std.

Observations are normalised *inside* ``apply`` with the running statistics held in the train
state, so a saved policy is self-contained. Actions live in ``[-1, 1]``:

* ``clip``: a ~ N(mu, sigma); the env receives clip(a, -1, 1); the log-prob is of the sampled,
  unclipped ``raw`` action (what was actually sampled).
* ``tanh``: u ~ N(mu, sigma), a = tanh(u); log-prob of a includes the tanh Jacobian.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence

import flax.linen as nn
import jax
import jax.numpy as jnp
from brax.training.acme import running_statistics

_ACTIVATIONS = {"tanh": nn.tanh, "relu": nn.relu, "swish": nn.swish, "elu": nn.elu}
_LOG_2PI = math.log(2.0 * math.pi)
_TANH_EPS = 1e-6


class MLP(nn.Module):
    hidden: Sequence[int]
    out: int
    activation: Callable = nn.tanh
    out_scale: float = 1.0
    precision: str = "default"  # explicit, so a global jax_default_matmul_precision leaves it

    @nn.compact
    def __call__(self, x):
        p = jax.lax.Precision(self.precision)
        ortho = nn.initializers.orthogonal
        for h in self.hidden:
            x = self.activation(nn.Dense(h, kernel_init=ortho(jnp.sqrt(2)), precision=p)(x))
        return nn.Dense(self.out, kernel_init=ortho(self.out_scale), precision=p)(x)


class GaussianPolicy(nn.Module):
    action_size: int
    hidden: Sequence[int]
    activation: Callable
    init_log_std: float
    precision: str = "default"

    @nn.compact
    def __call__(self, obs):
        mean = MLP(self.hidden, self.action_size, self.activation, 0.01, self.precision)(obs)
        log_std = self.param(
            "log_std", nn.initializers.constant(self.init_log_std), (self.action_size,)
        )
        return mean, jnp.broadcast_to(log_std, mean.shape)


class ValueNet(nn.Module):
    hidden: Sequence[int]
    activation: Callable
    precision: str = "default"

    @nn.compact
    def __call__(self, obs):
        return MLP(self.hidden, 1, self.activation, 1.0, self.precision)(obs)[..., 0]


def gaussian_log_prob(x: jax.Array, mean: jax.Array, log_std: jax.Array) -> jax.Array:
    """Sum over the last axis of the diagonal-Gaussian log density."""
    z = (x - mean) * jnp.exp(-log_std)
    return jnp.sum(-0.5 * z * z - log_std - 0.5 * _LOG_2PI, axis=-1)


@dataclasses.dataclass(frozen=True)
class PPONetworks:
    """Pure functions; ``normalizer`` is a ``RunningStatisticsState``."""

    policy: GaussianPolicy
    value: ValueNet
    obs_size: int
    action_size: int
    action_transform: str
    normalize_observations: bool
    obs_clip: float | None = None  # |normalised obs| clip (None = off)

    def init(self, key: jax.Array):
        kp, kv = jax.random.split(key)
        dummy = jnp.zeros((1, self.obs_size))
        return self.policy.init(kp, dummy), self.value.init(kv, dummy)

    def init_normalizer(self):
        return running_statistics.init_state(jnp.zeros((self.obs_size,), jnp.float32))

    def normalize(self, normalizer, obs: jax.Array) -> jax.Array:
        if not self.normalize_observations:
            return obs
        return running_statistics.normalize(obs, normalizer, max_abs_value=self.obs_clip)

    def dist_params(self, policy_params, normalizer, obs):
        return self.policy.apply(policy_params, self.normalize(normalizer, obs))

    def value_apply(self, value_params, normalizer, obs) -> jax.Array:
        return self.value.apply(value_params, self.normalize(normalizer, obs))

    # --- actions -------------------------------------------------------------------------
    def sample(self, policy_params, normalizer, obs, key):
        """Returns (env_action in [-1,1], raw sample, log-prob of the raw sample)."""
        mean, log_std = self.dist_params(policy_params, normalizer, obs)
        raw = mean + jnp.exp(log_std) * jax.random.normal(key, mean.shape)
        return self.postprocess(raw), raw, self.raw_log_prob(raw, mean, log_std)

    def deterministic(self, policy_params, normalizer, obs):
        mean, _ = self.dist_params(policy_params, normalizer, obs)
        return self.postprocess(mean)

    def postprocess(self, raw: jax.Array) -> jax.Array:
        return jnp.tanh(raw) if self.action_transform == "tanh" else jnp.clip(raw, -1.0, 1.0)

    def raw_log_prob(self, raw, mean, log_std) -> jax.Array:
        """Log-prob of a raw (pre-transform) sample, including the tanh Jacobian."""
        logp = gaussian_log_prob(raw, mean, log_std)
        if self.action_transform == "tanh":
            logp -= jnp.sum(2.0 * (jnp.log(2.0) - raw - jax.nn.softplus(-2.0 * raw)), axis=-1)
        return logp

    def env_action_to_raw(self, action: jax.Array) -> jax.Array:
        """Inverse of ``postprocess`` for actions recorded in [-1, 1] (demonstrations)."""
        if self.action_transform == "tanh":
            return jnp.arctanh(jnp.clip(action, -1.0 + _TANH_EPS, 1.0 - _TANH_EPS))
        return action

    def entropy(self, log_std: jax.Array) -> jax.Array:
        """Entropy of the (pre-transform) Gaussian, summed over action dims."""
        return jnp.sum(log_std + 0.5 * (1.0 + _LOG_2PI), axis=-1)


def make_networks(obs_size: int, action_size: int, cfg) -> PPONetworks:
    """Builds the actor-critic for ``cfg`` (a ``PPOConfig``)."""
    act = _ACTIVATIONS[cfg.activation]
    return PPONetworks(
        policy=GaussianPolicy(
            action_size, tuple(cfg.policy_hidden), act, cfg.init_log_std, cfg.network_precision
        ),
        value=ValueNet(tuple(cfg.value_hidden), act, cfg.network_precision),
        obs_size=obs_size,
        action_size=action_size,
        action_transform=cfg.action_transform,
        normalize_observations=cfg.normalize_observations,
        obs_clip=cfg.obs_clip,
    )
