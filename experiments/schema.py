"""Structured-config schemas for the Hydra CLI: a misspelt key or a wrong type fails loudly.

The schema mirrors ``demoppo_jax.config`` (the frozen dataclasses the library receives);
``to_train_config`` converts a resolved Hydra config into a ``TrainConfig``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, DictConfig, OmegaConf

from demoppo_jax.config import LfDConfig, PPOConfig, TrainConfig


def _sweep_schema(name: str, config_cls) -> type:
    """``sweep.<group>``: a list-or-null per setting of the group (null = not swept). Every
    setting is accepted here so that ``TrainConfig.validate`` can refuse an unsweepable one
    with the reason and the list of sweepable ones."""
    fields = [
        (f.name, list[Any] | None, field(default=None)) for f in dataclasses.fields(config_cls)
    ]
    return dataclasses.make_dataclass(name, fields)


LfDSweepSchema = _sweep_schema("LfDSweepSchema", LfDConfig)
PPOSweepSchema = _sweep_schema("PPOSweepSchema", PPOConfig)


@dataclass
class SweepSchema:
    """``sweep.lfd.coef='[0.1,1]' sweep.ppo.policy_lr='[1e-4,3e-4]'``: the grid of the listed
    values (first listed setting varies slowest) x seeds trains as one vmapped program."""

    lfd: Any = field(default_factory=LfDSweepSchema)
    ppo: Any = field(default_factory=PPOSweepSchema)


@dataclass
class EnvSchema:
    name: str = MISSING  # registered env (envs.names())
    episode_length: int | None = None  # time limit; null -> the env's default
    overrides: dict[str, Any] = field(default_factory=dict)  # env config keys (envs.default_config)
    # |obs| above it, or a non-finite obs/reward, ends the episode as diverged; null = off
    diverged_obs_limit: float | None = 1e6


@dataclass
class PPOSchema:
    preset: str = "paper"  # name of the preset this group came from (informational)
    num_envs: int = 4
    unroll_length: int = 1000
    num_minibatches: int = 1
    update_epochs: int = 40
    policy_lr: float = 3e-4
    value_lr: float = 1e-3
    gamma: float = 0.99
    gae_lambda: float = 0.97
    clip_eps: float = 0.2
    target_kl: float = 0.01
    entropy_coef: float = 0.0
    max_grad_norm: float = 0.5
    reward_scaling: float = 1.0
    normalize_observations: bool = True
    obs_clip: float | None = None
    normalize_advantages: bool = True
    policy_hidden: list[int] = field(default_factory=lambda: [64, 64])
    value_hidden: list[int] = field(default_factory=lambda: [64, 64])
    activation: str = "tanh"
    action_transform: str = "clip"
    init_log_std: float = -0.5
    network_precision: str = "default"  # MLP matmuls: default (TF32 on GPUs) | high | highest


@dataclass
class LfDSchema:
    ratio: float = 0.0
    demos: str | None = None
    num_clusters: int = 8
    num_action_clusters: int | None = None
    threshold_mode: str = "quantile"
    threshold: float = 1.0
    kmeans_iters: int = 25
    kmeans_tol: float = 1e-4
    kmeans_init: str = "kmeans++"
    kmeans_max_points: int = 8192
    stop_epoch: int = 1_000_000
    schedule: str = "constant"
    decay: float = 0.97
    advantage: str = "constant"
    advantage_constant: float = 1.0
    coef: float = 1.0
    term: str = "separate"
    holdout: float = 0.02
    action_limit: float = 1.0


@dataclass
class LoggingSchema:
    run_dir: str | None = None  # null -> runs/<env>/<timestamp>
    tensorboard: bool = True  # write TensorBoard events
    progress: bool = True  # tqdm progress bar
    keep_checkpoints: int = 3  # newest checkpoints kept
    checkpoint_every: int = 1  # chunks between checkpoints
    plot: bool = True  # learning-curve PNG at the end


@dataclass
class RunSchema:
    env: EnvSchema = field(default_factory=EnvSchema)
    ppo: PPOSchema = field(default_factory=PPOSchema)
    lfd: LfDSchema = field(default_factory=LfDSchema)
    logging: LoggingSchema = field(default_factory=LoggingSchema)
    total_steps: int = 200_000
    epochs_per_chunk: int = 5
    seed: int = 0
    seeds: int = 1
    lfd_sweep: list[float] = field(default_factory=list)
    sweep: SweepSchema = field(default_factory=SweepSchema)
    num_eval_envs: int = 4
    num_devices: int = 1
    resume: str | None = None  # run dir to continue
    # warm start a new run: networks from a run dir (policy, value, normaliser) or an exported
    # policy (policy, normaliser); env, episode length and PPO settings may differ
    init_from: str | None = None
    overwrite: bool = False  # allow starting a new run in a dir that holds another run
    matmul_precision: str = "highest"  # jax_default_matmul_precision (MJX needs fp32 matmuls)
    # wall-clock budget (s): checkpoint and stop after the first chunk that passes it
    time_limit_s: float | None = None
    # persistent XLA compilation cache: a resumed or repeated run loads its programs; null: off
    compilation_cache_dir: str | None = "~/.cache/demoppo_jax/xla"


def register() -> None:
    cs = ConfigStore.instance()
    cs.store(name="run_schema", node=RunSchema)


def to_train_config(cfg: DictConfig) -> TrainConfig:
    """Resolved Hydra config -> frozen ``TrainConfig`` (validated by the caller)."""
    c = OmegaConf.to_container(cfg, resolve=True)
    ppo = {k: v for k, v in c["ppo"].items() if k != "preset"}
    ppo["policy_hidden"] = tuple(ppo["policy_hidden"])
    ppo["value_hidden"] = tuple(ppo["value_hidden"])
    _known("ppo", ppo, PPOConfig)
    return TrainConfig(
        env=c["env"]["name"],
        env_overrides=tuple(sorted((k, _tuple(v)) for k, v in c["env"]["overrides"].items())),
        episode_length=c["env"]["episode_length"],
        diverged_obs_limit=c["env"]["diverged_obs_limit"],
        total_steps=c["total_steps"],
        epochs_per_chunk=c["epochs_per_chunk"],
        seed=c["seed"],
        seeds=c["seeds"],
        lfd_sweep=tuple(c["lfd_sweep"]),
        sweep=tuple(
            (f"{group}.{k}", tuple(v))
            for group in ("lfd", "ppo")
            for k, v in c["sweep"][group].items()
            if v is not None
        ),
        num_eval_envs=c["num_eval_envs"],
        num_devices=c["num_devices"],
        ppo=PPOConfig(**ppo),
        lfd=LfDConfig(**_known("lfd", c["lfd"], LfDConfig)),
    )


def _known(group: str, values: dict, cls) -> dict:
    """``values`` when every key is a field of ``cls``; else a ConfigError naming the bad key."""
    from demoppo_jax.config import ConfigError

    fields = [f.name for f in dataclasses.fields(cls)]
    bad = sorted(set(values) - set(fields))
    if bad:
        raise ConfigError(f"unknown key {group}.{bad[0]}; valid {group} keys: {', '.join(fields)}")
    return values


def _tuple(v):
    return tuple(v) if isinstance(v, list) else v
