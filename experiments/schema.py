"""Structured-config schemas for the Hydra CLI: a misspelt key or a wrong type fails loudly.

The ``ppo`` and ``lfd`` schemas are generated from ``demoppo_jax.config`` (the frozen dataclasses
the library receives, where every default and its meaning is written once); the YAML groups
carry only what they change. ``to_train_config`` converts a resolved config into a
``TrainConfig``.
"""

from __future__ import annotations

import dataclasses
import typing
from dataclasses import dataclass, field
from typing import Any

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, DictConfig, OmegaConf

from demoppo_jax.config import LFD_CONFIGS, ConfigError, LfDConfig, PPOConfig, TrainConfig


def _lfd_fields() -> dict[str, tuple[dataclasses.Field, type]]:
    """{name: (field, its class)} of LfDConfig and of every registered method's config class."""
    out = {f.name: (f, LfDConfig) for f in dataclasses.fields(LfDConfig)}
    for cls in LFD_CONFIGS.values():
        for f in dataclasses.fields(cls):
            out.setdefault(f.name, (f, cls))
    return out


def _sweep_schema(name: str, names) -> type:
    """``sweep.<group>``: a list-or-null per setting of the group (null = not swept). Every
    setting is accepted here so that ``TrainConfig.validate`` can refuse an unsweepable one
    with the reason and the list of sweepable ones."""
    return dataclasses.make_dataclass(
        name, [(n, list[Any] | None, field(default=None)) for n in names]
    )


LfDSweepSchema = _sweep_schema("LfDSweepSchema", [f.name for f in dataclasses.fields(LfDConfig)])
PPOSweepSchema = _sweep_schema("PPOSweepSchema", [f.name for f in dataclasses.fields(PPOConfig)])


@dataclass
class SweepSchema:
    """``sweep.lfd.coef='[0.1,1]' sweep.ppo.policy_lr='[1e-4,3e-4]'``: the grid of the listed
    values (first listed setting varies slowest) x seeds trains as one vmapped program."""

    lfd: Any = field(default_factory=LfDSweepSchema)
    ppo: Any = field(default_factory=PPOSweepSchema)


_TRAIN = {f.name: f.default for f in dataclasses.fields(TrainConfig)}


def _schema_of(name: str, config_cls, first: tuple = (), extra=()) -> type:
    """A structured-config schema with ``config_cls``'s fields, types and defaults (the library
    dataclass is the one place they are written), then ``extra`` (field, class) pairs; tuples
    become lists for OmegaConf."""
    fields = list(first)
    pairs = [(f, config_cls) for f in dataclasses.fields(config_cls)] + list(extra)
    for f, cls in pairs:
        t = typing.get_type_hints(cls)[f.name]
        if typing.get_origin(t) is tuple:
            fields.append((f.name, list[typing.get_args(t)[0]],
                           field(default_factory=lambda d=f.default: list(d))))  # fmt: skip
        else:
            fields.append((f.name, t, field(default=f.default)))
    return dataclasses.make_dataclass(name, fields)


@dataclass
class EnvSchema:
    name: str = MISSING  # registered env (envs.names())
    episode_length: int | None = _TRAIN["episode_length"]  # time limit; null -> the env's default
    overrides: dict[str, Any] = field(default_factory=dict)  # env config keys (envs.default_config)
    # |obs| above it, or a non-finite obs/reward, ends the episode as diverged; null = off
    diverged_obs_limit: float | None = _TRAIN["diverged_obs_limit"]


# ``preset``: the name of the preset group this ``ppo`` came from (informational)
PPOSchema = _schema_of("PPOSchema", PPOConfig, first=(("preset", str, field(default="paper")),))
LfDSchema = _schema_of("LfDSchema", LfDConfig)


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
    total_steps: int = _TRAIN["total_steps"]
    epochs_per_chunk: int = _TRAIN["epochs_per_chunk"]
    seed: int = _TRAIN["seed"]
    seeds: int = _TRAIN["seeds"]
    # the seeds themselves, when not seed, seed + 1, ...: seed_list=[0,1,2,200,201] (sets seeds)
    seed_list: list[int] = field(default_factory=list)
    lfd_sweep: list[float] = field(default_factory=list)
    sweep: SweepSchema = field(default_factory=SweepSchema)
    # named grid points, each crossed with the sweep: {name: {lfd: {key: value}, ppo: {...}}}
    # (the variant group holds whole grids: variant=attribution)
    variants: dict[str, Any] = field(default_factory=dict)
    num_eval_envs: int = _TRAIN["num_eval_envs"]
    num_devices: int = _TRAIN["num_devices"]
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
    """Stores the schemas; ``lfd`` takes every registered method's own settings too (call it
    again after ``guidance.register`` of a method with a config class of its own)."""
    cs = ConfigStore.instance()
    fields = _lfd_fields()
    extra = [(f, cls) for f, cls in fields.values() if cls is not LfDConfig]
    lfd = _schema_of("LfDSchema", LfDConfig, extra=extra)
    sweep_lfd = _sweep_schema("LfDSweepSchema", list(fields))
    sweep = dataclasses.make_dataclass("SweepSchema", [
        ("lfd", sweep_lfd, field(default_factory=sweep_lfd)),
        ("ppo", PPOSweepSchema, field(default_factory=PPOSweepSchema))])  # fmt: skip
    run = dataclasses.make_dataclass("RunSchema", [
        ("lfd", lfd, field(default_factory=lfd)),
        ("sweep", sweep, field(default_factory=sweep))], bases=(RunSchema,))  # fmt: skip
    cs.store(name="run_schema", node=run)
    # env/_schema: the typed env keys for every env file (make_demos and evaluate use env/ too)
    cs.store(group="env", name="_schema", node=EnvSchema)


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
        seeds=_seeds(c["seeds"], c["seed_list"]),
        seed_list=tuple(c["seed_list"]),
        variants=_variants(c["variants"]),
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
        lfd=_lfd_config(c["lfd"]),
    )


def _lfd_config(values: dict) -> LfDConfig:
    """The ``lfd`` node as its method's config class; a setting of another method's class
    is refused unless left at its default."""
    from demoppo_jax.config import lfd_config_class

    method = values.get("method", LfDConfig.method)
    cls = lfd_config_class(method)
    own = {f.name for f in dataclasses.fields(cls)}
    fields = _lfd_fields()
    for name, v in values.items():
        if name not in own and name in fields and v != fields[name][0].default:
            owner = next(m for m, c in LFD_CONFIGS.items() if c is fields[name][1])
            raise ConfigError(f"lfd.{name} is a setting of lfd.method={owner}, not of "
                              f"lfd.method={method}")  # fmt: skip
    return cls(**_known("lfd", {k: v for k, v in values.items() if k in own}, cls))


def _known(group: str, values: dict, cls) -> dict:
    """``values`` when its keys are exactly ``cls``'s fields; an unknown one is the user's
    ConfigError, a missing one a schema bug."""
    from demoppo_jax.config import ConfigError

    fields = [f.name for f in dataclasses.fields(cls)]
    bad = sorted(set(values) - set(fields))
    if bad:
        raise ConfigError(f"unknown key {group}.{bad[0]}; valid {group} keys: {', '.join(fields)}")
    missing = sorted(set(fields) - set(values))
    assert not missing, f"{group} schema lacks {missing}"
    return values


def _tuple(v):
    return tuple(v) if isinstance(v, list) else v


def _variants(variants: dict) -> tuple:
    """{name: {group: {key: value}}} -> ((name, (("group.key", value), ...)), ...)."""
    from demoppo_jax.config import ConfigError

    out = []
    for name, point in (variants or {}).items():
        if not isinstance(point, dict) or any(not isinstance(v, dict) for v in point.values()):
            raise ConfigError(
                f"variants.{name} must map groups to settings, e.g. {{lfd: {{threshold: 0.5}}}}; "
                f"got {point!r}"
            )
        bad = sorted(set(point) - {"lfd", "ppo"})
        if bad:
            raise ConfigError(f"variants.{name}.{bad[0]}: only lfd and ppo settings vary per run")
        out.append((str(name), tuple((f"{g}.{k}", _tuple(v)) for g, kv in point.items()
                                     for k, v in kv.items())))  # fmt: skip
    return tuple(out)


def _seeds(seeds: int, seed_list: list[int]) -> int:
    """The seed count: ``seed_list``'s length when given (``seeds`` then left at 1 or equal)."""
    from demoppo_jax.config import ConfigError

    if seed_list and seeds not in (_TRAIN["seeds"], len(seed_list)):
        raise ConfigError(
            f"seeds={seeds} but seed_list has {len(seed_list)} seeds: give one of them"
        )
    return len(seed_list) or seeds
