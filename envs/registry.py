"""Name -> environment registry (MuJoCo Playground style).

Every registered env is a ``brax.envs.base.Env`` whose ``reset(rng)`` / ``step(state, action)``
work on a single, unbatched state, take actions in ``[-1, 1]^action_size`` and report
``done`` for *termination only*; the training wrappers add the time limit, truncation and
auto-reset (``envs.wrappers``). Each entry has a ``default_config()`` factory returning a fresh
dict (never a shared mutable default) with at least ``episode_length``.
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Callable, Collection, Iterable, Mapping
from typing import Any

from brax.envs.base import Env

ConfigDict = dict[str, Any]


@dataclasses.dataclass(frozen=True)
class EnvSpec:
    name: str
    factory: Callable[..., Env]  # factory(**config) -> Env
    default_config: Callable[[], ConfigDict]
    description: str = ""
    # scripted_expert(env) -> policy(obs [B, obs], key) -> action [B, act]: a hand-written
    # demonstrator (``make_demos expert.algo=scripted``); None when the env has none
    scripted_expert: Callable[[Env], Callable] | None = None


_REGISTRY: dict[str, EnvSpec] = {}


def register(
    name: str,
    factory: Callable[..., Env],
    default_config: Callable[[], ConfigDict],
    description: str = "",
    scripted_expert: Callable[[Env], Callable] | None = None,
) -> None:
    """Registers ``factory`` under ``name``; re-registering a name is an error."""
    if name in _REGISTRY:
        raise ValueError(f"environment {name!r} is already registered")
    cfg = default_config()
    if "episode_length" not in cfg:
        raise ValueError(f"default_config() of {name!r} must define 'episode_length'")
    _REGISTRY[name] = EnvSpec(name, factory, default_config, description, scripted_expert)


def names() -> list[str]:
    """Sorted names of all registered environments."""
    return sorted(_REGISTRY)


def spec(name: str) -> EnvSpec:
    if name not in _REGISTRY:
        raise ValueError(f"unknown environment {name!r}; valid names: {', '.join(names())}")
    return _REGISTRY[name]


def default_config(name: str) -> ConfigDict:
    """A fresh copy of ``name``'s default config."""
    return copy.deepcopy(spec(name).default_config())


def _refuse_unknown(name: str, keys: Iterable[str], valid: Collection[str], hint: str = "") -> None:
    unknown = sorted(set(keys) - set(valid))
    if unknown:
        raise ValueError(
            f"unknown config key(s) {unknown} for environment {name!r}; "
            f"valid keys: {sorted(valid)}{hint}"
        )


def resolve_config(name: str, **overrides: Any) -> ConfigDict:
    """Default config of ``name`` with ``overrides`` applied; unknown keys are an error."""
    cfg = default_config(name)
    _refuse_unknown(name, overrides, cfg)
    cfg.update(overrides)
    return cfg


def constructor_config(
    name: str, defaults: Callable[[], ConfigDict], overrides: Mapping[str, Any]
) -> ConfigDict:
    """What the constructor of env ``name`` reads: ``defaults()`` (its ``default_config``,
    the one place its defaults live) less ``episode_length`` (the wrappers' key, which ``make``
    pops), updated by ``overrides``; an unknown key is the same error as ``resolve_config``'s."""
    cfg = defaults()
    del cfg["episode_length"]
    hint = " (episode_length goes to envs.make, for the wrappers)"
    _refuse_unknown(name, overrides, cfg, hint if "episode_length" in overrides else "")
    return {**cfg, **overrides}


def make(name: str, **overrides: Any) -> Env:
    """Builds environment ``name`` with its default config updated by ``overrides``.

    ``episode_length`` is not passed to the env (the wrappers apply it) but is stored on the
    returned env as ``env.episode_length``.
    """
    cfg = resolve_config(name, **overrides)
    episode_length = int(cfg.pop("episode_length"))
    if episode_length < 1:
        raise ValueError(f"episode_length must be >= 1, got {episode_length}")
    env = spec(name).factory(**cfg)
    env.episode_length = episode_length  # type: ignore[attr-defined]
    env.env_name = name  # type: ignore[attr-defined]
    return env
