"""Brax's Ant, Hopper and Humanoid on the MJX backend."""

from __future__ import annotations

import inspect
from typing import Any

from brax import envs as brax_envs

from envs.registry import register


def _brax_defaults(name: str) -> dict[str, Any]:
    """Keyword defaults of Brax's env constructor (the env's reward weights etc.)."""
    cls = brax_envs._envs[name]  # noqa: SLF001 - Brax keeps its registry private
    params = inspect.signature(cls.__init__).parameters
    cfg = {
        k: p.default
        for k, p in params.items()
        if k not in ("self", "backend", "kwargs") and p.default is not inspect.Parameter.empty
    }
    return cfg


def _make_factory(name: str):
    def factory(**cfg: Any):
        return brax_envs.get_environment(name, backend="mjx", **cfg)

    return factory


def _make_default_config(name: str):
    def default_config() -> dict[str, Any]:
        cfg = _brax_defaults(name)
        cfg["episode_length"] = 1000  # steps before truncation (Gym's MuJoCo time limit)
        return cfg

    return default_config


for _name in ("ant", "hopper", "humanoid"):
    register(
        _name,
        _make_factory(_name),
        _make_default_config(_name),
        description=f"Brax {_name} (MJX backend)",
    )
