"""Brax's Ant, Hopper and Humanoid on the MJX backend."""

from __future__ import annotations

import functools
import inspect
from typing import Any

from brax import envs as brax_envs

from demoppo_jax.envs.registry import register
from demoppo_jax.envs.solver import apply_solver_budget, pop_solver_budget
from demoppo_jax.envs.wrappers import traced_observation_size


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


@functools.cache
def _fast_class(cls: type) -> type:
    """``cls`` whose ``observation_size`` is ``traced_observation_size``, cached."""

    def observation_size(self) -> int:
        if "_obs_size" not in self.__dict__:
            self.__dict__["_obs_size"] = traced_observation_size(self.reset)
        return self.__dict__["_obs_size"]

    return type(cls.__name__, (cls,), {"observation_size": property(observation_size),
                                       "__module__": cls.__module__})  # fmt: skip


def _make_factory(name: str):
    def factory(**cfg: Any):
        budget = pop_solver_budget(name, cfg)
        env = _fast_class(brax_envs._envs[name])(backend="mjx", **cfg)  # noqa: SLF001
        env.sys = apply_solver_budget(env.sys, budget)
        return env

    return factory


def _make_default_config(name: str):
    def default_config() -> dict[str, Any]:
        cfg = _brax_defaults(name)
        cfg["episode_length"] = 1000  # steps before truncation (Gym's MuJoCo time limit)
        # MJX constraint solver budget per physics step; null = Brax's (hopper: 4 iterations,
        # MuJoCo's 50 line-search steps; ant, humanoid: 1 and 4). The line search runs all of
        # its steps under vmap, so hopper's 50 dominate its step time (BENCHMARKS.md).
        cfg["solver_iterations"] = None
        cfg["ls_iterations"] = None
        return cfg

    return default_config


for _name in ("ant", "hopper", "humanoid"):
    register(
        _name,
        _make_factory(_name),
        _make_default_config(_name),
        description=f"Brax {_name} (MJX backend)",
    )
