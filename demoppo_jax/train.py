"""The trainer: a pure ``make_train(config)`` factory (PureJaxRL / Brax style).

One *epoch* (rollout scan, normaliser update, GAE, the guidance method's demo rows — the
paper's K-means D_p selection by default — every SGD iteration) is one traced function
(``ppo``); ``epochs_per_chunk`` epochs run in a ``lax.scan`` chunk, vmapped over runs (seeds x
swept settings) and jitted once (``programs``). The host loop in ``experiments/`` evaluates,
logs and checkpoints between chunks.
"""

from __future__ import annotations

import dataclasses

import jax
import numpy as np
from jax.sharding import Mesh

from demoppo_jax import envs as envs_registry
from demoppo_jax import guidance
from demoppo_jax.config import TrainConfig
from demoppo_jax.guidance.base import DemoFrames, max_demo_frames
from demoppo_jax.networks import make_networks
from demoppo_jax.ppo import TrainingState, env_metrics
from demoppo_jax.programs import CHEAP_CPU_COMPILE, POOL_BYTES, Programs

__all__ = [
    "CHEAP_CPU_COMPILE",
    "POOL_BYTES",
    "Trainer",
    "TrainingState",
    "check_demos",
    "env_metrics",
    "make_env",
    "make_train",
]


@dataclasses.dataclass(frozen=True)
class Trainer(Programs):
    """What ``make_train`` returns: one run's pure epoch and its stages (``ppo.PPO``), the runs'
    start and their compiled programs (``programs.Programs``). All callables are pure; the
    jitted ones are cached here."""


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
    method = guidance.make(config.lfd, networks, capacity, config.values_over_runs)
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
